//! The tuner's search space over a law's gains, and the gains file it writes.

use auvms_config::ConfigFile;
use auvms_control::config::{ControllerConfig, ControllerKind, LawGains};
use auvms_experiments::tune::{
    dimension, from_point, section_toml, write_gains, GROUPS, K_FLOOR, RANGE_RATIO,
};
use ipc_types::CHANNELS;

#[test]
fn the_origin_is_the_base_config_and_a_coordinate_scales_one_group() {
    let base = ControllerConfig::default_for(ControllerKind::Pid);
    assert_eq!(dimension(ControllerKind::Pid), 9);
    assert_eq!(from_point(ControllerKind::Pid, &base, &[0.0; 9]), base);
    // The second coordinate is kp of the rotation group.
    let mut x = [0.0; 9];
    x[1] = 2f64.ln();
    let config = from_point(ControllerKind::Pid, &base, &x);
    for i in 0..CHANNELS {
        let expected = if GROUPS[1].contains(&i) { 2.0 } else { 1.0 };
        assert!((config.pid.kp[i] / base.pid.kp[i] - expected).abs() < 1e-12);
        assert_eq!(config.pid.ki[i], base.pid.ki[i]);
    }
}

#[test]
fn a_section_parses_as_a_controller_config() {
    let config = ControllerConfig::default_for(ControllerKind::Cflc);
    let text = format!("kind = \"cflc\"\n{}", section_toml(&config).unwrap());
    let parsed = ControllerConfig::from_toml_str(&text, std::path::Path::new("t.toml")).unwrap();
    assert_eq!(parsed, config);
}

#[test]
fn every_point_of_the_fsmadrc_space_is_a_valid_config() {
    let base = ControllerConfig::default_for(ControllerKind::Fsmadrc).with_paper_gains();
    assert_eq!(dimension(ControllerKind::Fsmadrc), 21);
    // k_min scaled far down and past k_max, w_o_min past w_o_max.
    let mut x = [0.0; 21];
    for g in 0..3 {
        x[9 + g] = 5.0; // k_min x 148: above k_max = 15
        x[15 + g] = 2.0; // w_o_min x 7.4: above w_o_max = 1200
    }
    x[9] = -5.0; // translation k_min x 0.0067: below 1/2
    let config = from_point(ControllerKind::Fsmadrc, &base, &x);
    config.validate().expect("repaired point is valid");
    let f = &config.fsmadrc;
    for i in 0..CHANNELS {
        assert!(f.k_min[i] >= K_FLOOR, "channel {i}: k_min {}", f.k_min[i]);
        assert!(f.k_max[i] >= RANGE_RATIO * f.k_min[i] * (1.0 - 1e-12));
        assert!(f.w_o_max[i] >= RANGE_RATIO * f.w_o_min[i] * (1.0 - 1e-12));
    }
    // No factor beyond ten either way.
    let mut far = [0.0; 21];
    far[0] = 9.0;
    let config = from_point(ControllerKind::Fsmadrc, &base, &far);
    assert!((config.fsmadrc.c[0] / base.fsmadrc.c[0] - 10.0).abs() < 1e-9);
    // A point inside the constraints is left as it is.
    let mut inside = [0.0; 21];
    inside[0] = 0.5;
    let config = from_point(ControllerKind::Fsmadrc, &base, &inside);
    assert!((config.fsmadrc.c[0] / base.fsmadrc.c[0] - 0.5f64.exp()).abs() < 1e-12);
    assert_eq!(config.fsmadrc.k_min, base.fsmadrc.k_min);
}

#[test]
fn a_written_gains_file_is_read_back_as_the_daemon_reads_it() {
    let base = ControllerConfig::default_for(ControllerKind::Fsmadrc).with_paper_gains();
    let mut x = [0.0; 21];
    x[3] = 0.3;
    let tuned = from_point(ControllerKind::Fsmadrc, &base, &x);
    let mut gains = LawGains::builtin().clone();
    gains.set_section_of(&tuned);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gains.toml");
    let notes = ["auvms tune test".to_owned()];
    write_gains(&path, &gains, &notes).unwrap();
    let read = LawGains::load(&path).unwrap();
    assert_eq!(read.fsmadrc, tuned.fsmadrc);
    assert_eq!(read.pid, LawGains::builtin().pid, "the others kept");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("# auvms tune test\n"), "{text}");
}

#[test]
fn only_a_toml_file_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["config.rs", "gains"] {
        let path = dir.path().join(name);
        let error = write_gains(&path, LawGains::builtin(), &[]).unwrap_err();
        assert!(error.to_string().contains(".toml"), "{error}");
        assert!(!path.exists());
    }
}
