//! Wall-clock names for output folders (`runs/20261212-075100`).

use jiff::Timestamp;

/// UTC `YYYYMMDD-HHMMSS` of `time`.
pub fn timestamp_utc(time: Timestamp) -> String {
    time.strftime("%Y%m%d-%H%M%S").to_string()
}

/// UTC `YYYYMMDD-HHMMSS` now.
pub fn now_utc() -> String {
    timestamp_utc(Timestamp::now())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(unix_s: i64) -> String {
        timestamp_utc(Timestamp::from_second(unix_s).unwrap())
    }

    #[test]
    fn a_known_instant_formats_as_its_utc_date() {
        // 2026-12-12 07:51:10 UTC
        assert_eq!(at(1_797_061_870), "20261212-075110");
        assert_eq!(at(0), "19700101-000000");
        // A leap day.
        assert_eq!(at(951_782_400), "20000229-000000");
    }
}
