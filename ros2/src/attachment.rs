//! The attachment rmw_zenoh puts on every sample (0.2.5, `attachment_helpers.cpp`): zenoh-ext's
//! serialisation of the sequence number (i64, little-endian), the source timestamp (i64 ns
//! since the Unix epoch, little-endian) and the publisher's 16-byte GID, an array written with
//! its length as a LEB128 varint (one byte, 0x10). 33 bytes; an rmw_zenoh subscriber drops a
//! sample without it.

/// The GID's length (`RMW_GID_STORAGE_SIZE`).
pub const GID_LEN: usize = 16;
/// The whole attachment's length.
pub const ATTACHMENT_LEN: usize = 8 + 8 + 1 + GID_LEN;

/// One sample's attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// Per publisher, from 1.
    pub sequence_number: i64,
    /// When the sample was published, ns since the Unix epoch.
    pub source_timestamp_ns: i64,
    pub gid: [u8; GID_LEN],
}

impl Attachment {
    pub fn to_bytes(&self) -> [u8; ATTACHMENT_LEN] {
        let mut out = [0u8; ATTACHMENT_LEN];
        out[0..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out[16] = GID_LEN as u8;
        out[17..].copy_from_slice(&self.gid);
        out
    }

    /// The attachment in `bytes`, or `None` when it is not rmw_zenoh's layout.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != ATTACHMENT_LEN || bytes[16] != GID_LEN as u8 {
            return None;
        }
        let i64_at =
            |at: usize| i64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or_default());
        let mut gid = [0u8; GID_LEN];
        gid.copy_from_slice(&bytes[17..]);
        Some(Self {
            sequence_number: i64_at(0),
            source_timestamp_ns: i64_at(8),
            gid,
        })
    }
}

/// A GID for the entity whose liveliness token is `token`: its 128-bit FNV-1a hash. rmw_zenoh
/// hashes the token too (with XXH3-128); peers only compare GIDs, never recompute them.
pub fn gid_of(token: &str) -> [u8; GID_LEN] {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let hash = token
        .bytes()
        .fold(OFFSET, |h, b| (h ^ u128::from(b)).wrapping_mul(PRIME));
    hash.to_le_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_seq_stamp_length_gid() {
        let a = Attachment {
            sequence_number: 0x0102_0304_0506_0708,
            source_timestamp_ns: -2,
            gid: std::array::from_fn(|i| i as u8 + 0xA0),
        };
        let bytes = a.to_bytes();
        assert_eq!(bytes.len(), 33);
        assert_eq!(&bytes[0..8], &[8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(
            &bytes[8..16],
            &[0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]
        );
        assert_eq!(bytes[16], 0x10);
        assert_eq!(bytes[17], 0xA0);
        assert_eq!(bytes[32], 0xAF);
        assert_eq!(Attachment::from_bytes(&bytes), Some(a));
        assert_eq!(Attachment::from_bytes(&bytes[..32]), None);
        let mut bad = bytes;
        bad[16] = 0x0F;
        assert_eq!(Attachment::from_bytes(&bad), None);
    }

    #[test]
    fn gids_differ_between_tokens() {
        assert_ne!(gid_of("@ros2_lv/0/a/0/1/MP"), gid_of("@ros2_lv/0/a/0/2/MP"));
        assert_eq!(gid_of("x"), gid_of("x"));
    }
}
