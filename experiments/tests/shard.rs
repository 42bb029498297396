//! A sweep's shards: parsing `I/N`, owning each draw once, the inputs' digest.

use auvms_experiments::shard::{digest, Shard};

#[test]
fn a_shard_is_i_of_n_with_i_below_n() {
    assert_eq!("1/4".parse(), Ok(Shard { index: 1, count: 4 }));
    for bad in ["4/4", "0/0", "1", "a/2", "-1/2"] {
        let error = bad.parse::<Shard>().unwrap_err();
        assert!(error.contains("I/N"), "{bad}: {error}");
    }
}

#[test]
fn the_shards_of_n_own_every_draw_once() {
    let shards: Vec<Shard> = (0..3).map(|index| Shard { index, count: 3 }).collect();
    for draw in 0..20 {
        assert_eq!(shards.iter().filter(|s| s.owns(draw)).count(), 1);
    }
}

#[test]
fn the_digest_tells_different_inputs_apart() {
    let a = digest(&["x".into(), "y".into()]);
    assert_eq!(a, digest(&["x".into(), "y".into()]));
    assert_ne!(a, digest(&["xy".into()]));
    assert_ne!(a, digest(&["x".into(), "z".into()]));
}
