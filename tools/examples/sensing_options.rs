//! Compares the design choices under a sensor suite (docs/results.md, "Sensing"): every law
//! on the given scenarios in process, under the shipped sensing policy and with each of its
//! parts turned off, with the rms errors on the true state, the saturated fraction and the
//! command chatter `sum_k sum_i |u_i[k] - u_i[k-1]| / limit_i` per second.
//!
//!     cargo run --release -p auvms-tools --example sensing_options -- task1_sensors task2_sensors
//!
//! `PER_CHANNEL=1` adds each run's saturated fraction per channel on stderr; `TAU`, `BUDGET`,
//! `CMD` and `ZETA` override the policies' `disturbance_time_s`,
//! `command_variation_budget_per_s`, `command_bandwidth_factor` and `cflc_min_damping` (the
//! rows without a budget, a command filter or CFLC's damping keep none); `NYQ=0` turns the
//! Nyquist bound off in every row.
//!
//! `SWEEP=50` runs the last row's policy instead over the first 50 draws of `auvms sweep`
//! on each scenario and prints, per law, the mean tracking cost and command variation and the
//! draws over 1 % saturated, and per draw how often FSMADRC is ahead of PID and CFLC (and at
//! no more command variation).

use auvms_control::config::ControllerKind;
use auvms_control::sensing::SensingPolicy;
use auvms_eval::kinematics::EndEffector;
use auvms_eval::{metrics, trace::Trace};
use auvms_experiments::configs;
use ipc_types::CHANNELS;

fn main() -> anyhow::Result<()> {
    let scenarios: Vec<String> = std::env::args().skip(1).collect();
    let scenarios = if scenarios.is_empty() {
        vec!["task1_sensors".to_owned(), "task2_sensors".to_owned()]
    } else {
        scenarios
    };
    let model = plant_sim::default_model();
    let policies = policies();
    if let Some(draws) = env("SWEEP") {
        let (_, shipped) = policies[policies.len() - 1];
        for name in &scenarios {
            sweep_row(&model, name, draws as usize, &shipped)?;
        }
        return Ok(());
    }
    for name in &scenarios {
        table(&model, name, &policies)?;
    }
    Ok(())
}

/// The environment variable `name` as a number.
fn env(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok())
}

/// The rows: the shipped policy with each part off, then the shipped one, all with the
/// environment's overrides.
fn policies() -> [(&'static str, SensingPolicy); 7] {
    let shipped = SensingPolicy::default();
    let off = |change: fn(&mut SensingPolicy)| {
        let mut policy = shipped;
        change(&mut policy);
        policy
    };
    let policies = [
        (
            "no command budget",
            off(|p| p.command_variation_budget_per_s = 0.0),
        ),
        (
            "unfiltered compensation",
            off(|p| p.compensation_bandwidth_rad_s = 0.0),
        ),
        ("no jump smoothing", off(|p| p.jump_time_s = 0.0)),
        (
            "no command filter",
            off(|p| p.command_bandwidth_factor = 0.0),
        ),
        ("CFLC undamped", off(|p| p.cflc_min_damping = 0.0)),
        ("no Nyquist bound", off(|p| p.nyquist_bound = false)),
        ("shipped", shipped),
    ];
    policies.map(|(label, mut p)| {
        if let Some(tau) = env("TAU") {
            p.disturbance_time_s = tau;
        }
        // These three only where the row has the part on: a row without it keeps none.
        let where_on = |field: &mut f64, name: &str| {
            if let Some(value) = env(name).filter(|_| *field > 0.0) {
                *field = value;
            }
        };
        where_on(&mut p.command_variation_budget_per_s, "BUDGET");
        where_on(&mut p.command_bandwidth_factor, "CMD");
        where_on(&mut p.cflc_min_damping, "ZETA");
        if env("NYQ") == Some(0.0) {
            p.nyquist_bound = false;
        }
        (label, p)
    })
}

/// The table of scenario `name`: every law under every policy.
fn table(
    model: &plant_sim::params::ModelParams,
    name: &str,
    policies: &[(&str, SensingPolicy)],
) -> anyhow::Result<()> {
    let scenario = auvms_scenario::load_scenario(name)?;
    let ee = EndEffector::new(model);
    let fk = |q: &[f64; CHANNELS]| ee.position_ned_m(q);
    println!("# {name}");
    println!("| law | policy | rms pos (m) | rms att (rad) | rms joint (rad) | tracking cost | command variation | saturated (%) | chatter (1/s) | safe |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---|");
    for kind in ControllerKind::ALL {
        for (label, policy) in policies {
            let config = configs::for_run(kind, model, &scenario)?;
            let ticks =
                auvms_inprocess::run_with_sensing_policy(model, &scenario, &config, policy)?;
            let trace = Trace::new(kind.name(), ticks);
            let m = metrics::compute(&trace, &scenario.actuator_limits, &fk, &scenario.payload);
            // The command's total variation per second of run, in channel limits.
            let chatter = m.command_variation / scenario.duration_s;
            if std::env::var_os("PER_CHANNEL").is_some() {
                let per: Vec<String> = (0..CHANNELS)
                    .map(|i| {
                        let n = trace
                            .ticks
                            .iter()
                            .filter(|t| t.u[i].abs() >= scenario.actuator_limits[i])
                            .count();
                        format!("{:.1}", 100.0 * n as f64 / trace.ticks.len() as f64)
                    })
                    .collect();
                eprintln!(
                    "{} {label}: saturated % per channel {}",
                    kind.name(),
                    per.join(" ")
                );
            }
            println!(
                "| {} | {label} | {:.4} | {:.4} | {:.4} | {:.4} | {:.1} | {:.2} | {:.1} | {} |",
                kind.name(),
                m.rms_pos_error_m,
                m.rms_att_error_rad,
                m.rms_joint_error_rad,
                m.tracking_cost,
                m.command_variation,
                100.0 * m.saturated_fraction,
                chatter,
                if trace.went_safe() { "yes" } else { "no" },
            );
        }
    }
    Ok(())
}

/// `SWEEP=N`: the last row's policy (the shipped one, with the overrides) over the first `N`
/// draws of `auvms sweep` on `name` (`sweep::samples`, the same draws and seeds), every law
/// on each draw: per law the mean tracking cost and command variation and the draws over 1 %
/// saturated, and per draw FSMADRC against PID and CFLC, as the sensing issue's done-when
/// reads a single run.
fn sweep_row(
    model: &plant_sim::params::ModelParams,
    name: &str,
    draws: usize,
    policy: &SensingPolicy,
) -> anyhow::Result<()> {
    let scenario = auvms_scenario::load_scenario(name)?;
    let samples = auvms_experiments::sweep::samples(draws, scenario.seed);
    let indexed: Vec<_> = samples.iter().enumerate().collect();
    let mut per_law = Vec::new();
    for kind in ControllerKind::ALL {
        let config = configs::for_run(kind, model, &scenario)?;
        let run = |model: &_, scenario: &_, config: &auvms_control::ControllerConfig| {
            auvms_inprocess::run_with_sensing_policy(model, scenario, config, policy)
                .map(|ticks| Trace::new(config.kind.name(), ticks))
        };
        let results =
            auvms_experiments::sweep::run_draws_with(model, &scenario, &config, &indexed, run);
        let by_draw: Vec<Option<metrics::Metrics>> = results.into_iter().map(|(_, m)| m).collect();
        per_law.push((kind, by_draw));
    }
    println!("# {name}, {draws} sweep draws");
    println!("| law | mean tracking cost | mean command variation | draws over 1 % saturated | diverged |");
    println!("|---|---:|---:|---:|---:|");
    for (kind, runs) in &per_law {
        let ok: Vec<&metrics::Metrics> = runs.iter().flatten().collect();
        let mean = |f: fn(&metrics::Metrics) -> f64| {
            ok.iter().map(|m| f(m)).sum::<f64>() / ok.len().max(1) as f64
        };
        println!(
            "| {} | {:.3} | {:.1} | {} | {} |",
            kind.name(),
            mean(|m| m.tracking_cost),
            mean(|m| m.command_variation),
            ok.iter().filter(|m| m.saturated_fraction > 0.01).count(),
            runs.len() - ok.len(),
        );
    }
    let runs_of = |k: ControllerKind| &per_law.iter().find(|(kind, _)| *kind == k).unwrap().1;
    let fsmadrc = runs_of(ControllerKind::Fsmadrc);
    for baseline in [ControllerKind::Pid, ControllerKind::Cflc] {
        let pairs = fsmadrc
            .iter()
            .zip(runs_of(baseline))
            .filter_map(|(f, b)| f.as_ref().zip(b.as_ref()));
        let (mut ahead, mut ahead_smoother) = (0, 0);
        for (f, b) in pairs {
            if f.tracking_cost < b.tracking_cost {
                ahead += 1;
                if f.command_variation <= b.command_variation {
                    ahead_smoother += 1;
                }
            }
        }
        println!(
            "fsmadrc ahead of {} on tracking in {ahead} of {draws} draws, at no more command variation in {ahead_smoother}",
            baseline.name()
        );
    }
    Ok(())
}
