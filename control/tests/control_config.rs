//! The controller config: shipped defaults, TOML round trip, and an error naming the key and
//! the allowed range for every bad value.

use std::path::Path;

use auvms_config::{ConfigError, ConfigFile};
use auvms_control::CHANNELS;
use auvms_control::{AnyController, Controller, ControllerConfig, ControllerKind};

const LIMITS: [f64; CHANNELS] = [
    1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0, 150.0, 150.0, 150.0,
];
const FILE: &str = "controller.toml";

#[test]
fn every_kind_has_a_default_config_that_validates_and_builds() {
    for kind in ControllerKind::ALL {
        let config = ControllerConfig::default_for(kind);
        config.validate().expect("the shipped defaults are valid");
        let controller = AnyController::from_config(&config, &LIMITS).expect("builds");
        assert_eq!(controller.kind(), kind);
        assert_eq!(controller.name(), kind.name());
    }
}

#[test]
fn the_default_config_survives_a_toml_round_trip() {
    for kind in ControllerKind::ALL {
        let config = ControllerConfig::default_for(kind);
        let text = toml::to_string(&config).expect("serialises");
        let back = ControllerConfig::from_toml_str(&text, Path::new(FILE)).expect("parses");
        assert_eq!(back, config);
    }
}

#[test]
fn a_file_with_only_the_kind_takes_the_shipped_gains() {
    let config =
        ControllerConfig::from_toml_str("kind = \"ladrc\"\n", Path::new(FILE)).expect("parses");
    assert_eq!(config, ControllerConfig::default_for(ControllerKind::Ladrc));
}

#[test]
fn a_section_may_set_only_some_gains() {
    let text = "kind = \"pid\"\n[pid]\nkp = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]\n";
    let config = ControllerConfig::from_toml_str(text, Path::new(FILE)).expect("parses");
    assert_eq!(config.pid.kp[8], 9.0);
    // The keys left out keep their shipped (tuned) values.
    assert_eq!(config.pid.ki, ControllerConfig::default().pid.ki);
    assert_ne!(config.pid.ki, auvms_control::config::PidGains::default().ki);
}

fn message(error: ConfigError) -> String {
    error.to_string()
}

#[test]
fn an_array_of_the_wrong_length_is_refused_with_its_section_and_key() {
    // A section is read over the shipped one (so it may give only some keys), which leaves
    // the error at the section's line, naming the key.
    let text = "kind = \"pid\"\n[pid]\nkp = [1.0, 2.0]\n";
    let error =
        message(ControllerConfig::from_toml_str(text, Path::new(FILE)).expect_err("refused"));
    assert!(
        error.contains("line 2") && error.contains("`kp`") && error.contains("length 9"),
        "{error}"
    );
}

#[test]
fn unknown_keys_and_kinds_are_refused_with_their_name() {
    for (text, named) in [
        ("kind = \"fsmadrc\"\ngain = 3.0\n", "gain"),
        ("kind = \"fsmadrc\"\n[fsmadrc]\nk = [1.0]\n", "k"),
        ("kind = \"pid\"\n[pid]\nkf = 1.0\n", "kf"),
        ("kind = \"lqr\"\n", "lqr"),
    ] {
        let error =
            message(ControllerConfig::from_toml_str(text, Path::new(FILE)).expect_err("refused"));
        assert!(error.contains(FILE), "{error}");
        assert!(error.contains(named), "`{named}` not named in: {error}");
    }
}

/// One bad value, set on the shipped config, and the key its error must name.
struct Case {
    key: &'static str,
    set: fn(&mut ControllerConfig),
}

const CASES: &[Case] = &[
    Case {
        key: "sample_period_s",
        set: |c| c.sample_period_s = 0.0,
    },
    Case {
        key: "sample_period_s",
        set: |c| c.sample_period_s = f64::NAN,
    },
    Case {
        key: "b0[4]",
        set: |c| c.b0[4] = 0.0,
    },
    Case {
        key: "b0[0]",
        set: |c| c.b0[0] = -0.01,
    },
    Case {
        key: "b0[8]",
        set: |c| c.b0[8] = f64::INFINITY,
    },
    Case {
        key: "output_limits[2]",
        set: |c| {
            c.output_limits = Some({
                let mut l = LIMITS;
                l[2] = -1.0;
                l
            })
        },
    },
    Case {
        key: "output_limits[0]",
        set: |c| {
            c.output_limits = Some({
                let mut l = LIMITS;
                l[0] = 0.0;
                l
            })
        },
    },
    Case {
        key: "fsmadrc.c[0]",
        set: |c| c.fsmadrc.c[0] = 0.0,
    },
    Case {
        key: "fsmadrc.e_max[1]",
        set: |c| c.fsmadrc.e_max[1] = 0.0,
    },
    Case {
        key: "fsmadrc.e_dot_max[6]",
        set: |c| c.fsmadrc.e_dot_max[6] = -3.0,
    },
    Case {
        key: "fsmadrc.k_min[2]",
        set: |c| c.fsmadrc.k_min[2] = -1.0,
    },
    Case {
        key: "fsmadrc.k_max[3]",
        set: |c| c.fsmadrc.k_max[3] = c.fsmadrc.k_min[3],
    },
    Case {
        key: "fsmadrc.k_max[5]",
        set: |c| c.fsmadrc.k_max[5] = f64::NAN,
    },
    Case {
        key: "fsmadrc.w_o_min[0]",
        set: |c| c.fsmadrc.w_o_min[0] = 0.0,
    },
    Case {
        key: "fsmadrc.w_o_max[7]",
        set: |c| c.fsmadrc.w_o_max[7] = 300.0,
    },
    Case {
        key: "fsmadrc.w_o_max[4]",
        set: |c| c.fsmadrc.w_o_max[4] = 1e9,
    },
    Case {
        key: "smadrc.c[3]",
        set: |c| c.smadrc.c[3] = -10.0,
    },
    Case {
        key: "smadrc.k[1]",
        set: |c| c.smadrc.k[1] = -0.5,
    },
    Case {
        key: "smadrc.w_o[0]",
        set: |c| c.smadrc.w_o[0] = 0.0,
    },
    Case {
        key: "ladrc.w_c[8]",
        set: |c| c.ladrc.w_c[8] = 0.0,
    },
    Case {
        key: "ladrc.w_o[2]",
        set: |c| c.ladrc.w_o[2] = -400.0,
    },
    Case {
        key: "pid.kp[0]",
        set: |c| c.pid.kp[0] = -1.0,
    },
    Case {
        key: "pid.ki[4]",
        set: |c| c.pid.ki[4] = f64::NAN,
    },
    Case {
        key: "pid.kd[6]",
        set: |c| c.pid.kd[6] = f64::INFINITY,
    },
    Case {
        key: "pid.derivative_filter_s[1]",
        set: |c| c.pid.derivative_filter_s[1] = -0.01,
    },
    Case {
        key: "cflc.e_max[0]",
        set: |c| c.cflc.e_max[0] = 0.0,
    },
    Case {
        key: "cflc.e_dot_max[3]",
        set: |c| c.cflc.e_dot_max[3] = f64::NAN,
    },
    Case {
        key: "cflc.k_c[5]",
        set: |c| c.cflc.k_c[5] = 0.0,
    },
    Case {
        key: "cflc.derivative_filter_s[7]",
        set: |c| c.cflc.derivative_filter_s[7] = 11.0,
    },
];

#[test]
fn every_bad_value_is_refused_with_its_key_and_allowed_range() {
    for case in CASES {
        // Whichever kind runs: a bad value in any section is an error.
        for kind in [ControllerKind::Fsmadrc, ControllerKind::Pid] {
            let mut config = ControllerConfig::default_for(kind);
            (case.set)(&mut config);
            let error = config.validate().expect_err(case.key);
            match &error {
                ConfigError::Invalid { key, allowed, .. } => {
                    assert_eq!(key, case.key);
                    assert!(allowed.starts_with("allowed:"), "{key}: {allowed}");
                }
                other => panic!("{}: unexpected error {other}", case.key),
            }
            assert!(
                AnyController::from_config(&config, &LIMITS).is_err(),
                "{}",
                case.key
            );
        }
    }
}

#[test]
fn an_empty_fuzzy_range_is_named_as_such() {
    let mut config = ControllerConfig::default();
    config.fsmadrc.w_o_max[2] = config.fsmadrc.w_o_min[2];
    let error = message(config.validate().expect_err("empty range"));
    assert!(
        error.contains("fsmadrc.w_o_max[2]") && error.contains("fsmadrc.w_o_min[2]"),
        "{error}"
    );
    assert!(error.contains("must not be empty"), "{error}");
}

#[test]
fn a_bad_value_in_a_file_names_the_file_and_the_key() {
    let text = "kind = \"smadrc\"\nb0 = [0.01, 0.01, 0.0, 0.1, 0.1, 0.1, 2.0, 2.0, 2.0]\n";
    let error =
        message(ControllerConfig::from_toml_str(text, Path::new(FILE)).expect_err("refused"));
    assert!(error.starts_with(FILE), "{error}");
    assert!(
        error.contains("b0[2]") && error.contains("allowed"),
        "{error}"
    );
}

#[test]
fn bad_actuator_limits_from_the_caller_are_refused() {
    let config = ControllerConfig::default();
    for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        let mut limits = LIMITS;
        limits[3] = bad;
        let error = AnyController::from_config(&config, &limits).expect_err("refused");
        assert!(message(error).contains("actuator_limits[3]"), "limit {bad}");
    }
}

#[test]
fn the_effective_limit_is_the_tighter_of_config_and_actuator() {
    let mut config = ControllerConfig::default();
    let mut configured = [500.0; CHANNELS];
    configured[6] = 100.0;
    config.output_limits = Some(configured);
    let effective = config.effective_limits(&LIMITS).expect("valid");
    assert_eq!(
        effective,
        [500.0, 500.0, 500.0, 300.0, 300.0, 300.0, 100.0, 150.0, 150.0]
    );
}

#[test]
fn output_limits_built_directly_must_be_finite_and_positive() {
    use auvms_control::OutputLimits;
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut limits = LIMITS;
        limits[2] = bad;
        let error = OutputLimits::new(limits).expect_err("refused");
        assert!(message(error).contains("output limit[2]"), "limit {bad}");
    }
    assert_eq!(OutputLimits::new(LIMITS).expect("valid").get(6), 150.0);
}

#[test]
fn the_built_in_gains_file_is_valid_and_supplies_the_shipped_gains() {
    use auvms_control::config::{
        CflcGains, LawGains, PidGains, BUILTIN_GAINS_NAME, BUILTIN_GAINS_TOML,
    };
    let parsed = LawGains::from_toml_str(BUILTIN_GAINS_TOML, Path::new(BUILTIN_GAINS_NAME))
        .expect("gains/tuned.toml is valid");
    assert_eq!(&parsed, LawGains::builtin());
    for kind in ControllerKind::ALL {
        assert_eq!(ControllerConfig::default_for(kind).gains(), parsed);
    }
    // The baselines' are not the optimiser's starting points.
    assert_ne!(parsed.pid, PidGains::default());
    assert_ne!(parsed.cflc, CflcGains::default());
}

#[test]
fn the_paper_gains_file_holds_the_papers_settings() {
    use auvms_control::config::{FsmadrcGains, LadrcGains, LawGains, SmadrcGains};
    let paper = LawGains::paper();
    assert_eq!(paper.fsmadrc, FsmadrcGains::paper());
    assert_eq!(paper.smadrc, SmadrcGains::paper());
    assert_eq!(paper.ladrc, LadrcGains::paper());
    let adrc = ControllerConfig::default().with_paper_gains();
    assert_eq!(
        (adrc.fsmadrc, adrc.smadrc, adrc.ladrc),
        (paper.fsmadrc, paper.smadrc, paper.ladrc)
    );
}

#[test]
fn a_malformed_gains_file_is_refused_naming_the_file_and_the_key() {
    use auvms_control::config::LawGains;
    let cases = [
        (
            "[pid]
kq = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
",
            "pid.kq",
        ),
        (
            "[lqr]
q = 1.0
",
            "lqr",
        ),
        (
            "[pid]
kp = [1.0, 1.0]
",
            "pid.kp",
        ),
        (
            "[smadrc]
k = [0.4, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
",
            "smadrc.k[0]",
        ),
    ];
    for (text, key) in cases {
        let error = LawGains::from_toml_str(text, Path::new("gains.toml"))
            .expect_err("refused")
            .to_string();
        assert!(
            error.contains("gains.toml") && error.contains(key),
            "{key}: {error}"
        );
    }
}

#[test]
fn a_config_read_over_a_gains_file_keeps_its_own_keys_and_takes_the_rest_from_the_file() {
    use auvms_control::config::LawGains;
    let text = "kind = \"pid\"\n[pid]\nkp = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]\n";
    let given: toml::Table = toml::from_str(text).unwrap();
    let mut gains = LawGains::default();
    gains.pid.ki = [0.5; CHANNELS];
    let config = ControllerConfig::from_toml_str(text, Path::new(FILE))
        .unwrap()
        .over_gains(&gains, Some(&given))
        .expect("rebased");
    assert_eq!(config.pid.kp[8], 9.0);
    assert_eq!(config.pid.ki, [0.5; CHANNELS]);
    assert_eq!(config.fsmadrc, gains.fsmadrc);
    assert_eq!(config.cflc, gains.cflc);
    // With no keys of its own, a config takes the gains file whole.
    let plain = ControllerConfig::default()
        .over_gains(&gains, None)
        .unwrap();
    assert_eq!(plain.gains(), gains);
}

#[test]
fn a_written_gains_file_reads_back_bit_for_bit() {
    use auvms_control::config::LawGains;
    let mut gains = LawGains::builtin().clone();
    gains.pid.kp[3] = std::f64::consts::PI * 1e3;
    gains.fsmadrc.w_o_min[0] = 1.0 / 3.0;
    let text = gains
        .to_file_text(&["auvms tune --controller pid: a note".to_owned()])
        .unwrap();
    assert!(
        text.starts_with("# auvms tune --controller pid: a note\n"),
        "{text}"
    );
    let back = LawGains::from_toml_str(&text, Path::new("written.toml")).unwrap();
    assert_eq!(back, gains);
}

#[test]
fn the_paper_gains_are_the_papers_settings_whatever_is_shipped() {
    use auvms_control::config::FsmadrcGains;
    let paper = ControllerConfig::default_for(ControllerKind::Fsmadrc).with_paper_gains();
    let f: &FsmadrcGains = &paper.fsmadrc;
    for i in 0..9 {
        assert_eq!(
            (f.c[i], f.e_max[i], f.e_dot_max[i]),
            (10.0, 0.3, 3.0),
            "channel {i}"
        );
        assert_eq!((f.k_min[i], f.k_max[i]), (1.0, 15.0));
        assert_eq!((f.w_o_min[i], f.w_o_max[i]), (400.0, 1200.0));
    }
    // The baselines keep their tuned gains.
    assert_eq!(
        paper.pid,
        ControllerConfig::default_for(ControllerKind::Pid).pid
    );
}

#[test]
fn an_fsmadrc_section_naming_one_key_keeps_the_shipped_others() {
    let text = "kind = \"fsmadrc\"\n[fsmadrc]\nc = [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]\n";
    let config = ControllerConfig::from_toml_str(text, std::path::Path::new("f.toml")).unwrap();
    let shipped = ControllerConfig::default_for(ControllerKind::Fsmadrc);
    assert_eq!(config.fsmadrc.c, [5.0; 9]);
    assert_eq!(config.fsmadrc.w_o_max, shipped.fsmadrc.w_o_max);
    assert_eq!(config.fsmadrc.k_min, shipped.fsmadrc.k_min);
}
