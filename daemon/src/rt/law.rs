//! One controller tick's computation from a [`PlantState`]: the same code runs over IPC and
//! in-process, so both see the same inputs in the same order and give bit-identical results.

use auvms_config::ConfigError;
use auvms_scenario::Scenario;
use ipc_types::{PlantState, CHANNELS};

use auvms_control::config::{ControllerConfig, ControllerKind, InputGainMode};
use auvms_control::reference::{Reference, ReferenceSample};
use auvms_control::sensing::{acceleration_costs, Sensing, SensingPolicy, SensorInfo};
use auvms_control::{AnyController, ControlOutput, Controller, Measurement, NonFiniteInput};
use auvms_control::{HeldPayload, InputGainModel};
use auvms_scenario::SensorSpec;

/// The control laws and the scenario's reference: all six laws are built from the config at
/// start-up (each with the config's gains, `b0` and limits), and the one that runs is chosen by
/// an index, so that switching law mid-run (`auvms ctl switch`) allocates nothing.
#[derive(Debug, Clone)]
pub struct ControlLaw {
    /// One per kind, in the order of [`ControllerKind::ALL`].
    laws: [AnyController; ControllerKind::ALL.len()],
    /// The index of the law that runs.
    active: usize,
    reference: Reference,
    /// A reference given from outside (`reference_source = "external"`), tracked instead of
    /// the scenario's; `None` tracks the scenario's.
    given: Option<ReferenceSample>,
    /// `b0` from the nominal model each tick (`b0_mode = "model"`), or `None` for the
    /// config's fixed `b0`.
    input_gain: Option<InputGainModel>,
    /// Whether the inputs are decoupled through the nominal inertia (`b0_mode = "decoupled"`).
    decoupled: bool,
    /// Sequence number of the state the controller last stepped on (or was reset from).
    last_seq: Option<u64>,
    /// While DEGRADED: the active law and `last_seq` as they were at the last fresh state,
    /// put back when a fresh state comes (`ControlLaw::end_prediction`).
    before_prediction: Option<(AnyController, Option<u64>)>,
}

/// What a tick computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutput {
    pub reference: ReferenceSample,
    pub output: ControlOutput,
}

/// The position of `kind` in [`ControllerKind::ALL`] (and in [`ControlLaw`]'s laws).
fn index_of(kind: ControllerKind) -> usize {
    ControllerKind::ALL
        .iter()
        .position(|&k| k == kind)
        .unwrap_or_default()
}

/// The measurement in `state`, `periods` after the previous one: the measured `q`, `q'`, which
/// channels are fresh samples and whether rates are measured. Never the true state.
fn measurement(state: &PlantState, periods: u32) -> Measurement {
    Measurement {
        q: state.q,
        qd: state.qd,
        periods,
        fresh: state.fresh_mask,
        rates_measured: state.rates_measured(),
    }
}

/// What the controller knows of `spec`'s sensors on a loop of period `h_s`: the sample
/// interval is the plant's, `round(1 / (rate_hz h))` periods (`auvms-sensors`).
pub fn sensor_info(spec: &SensorSpec, h_s: f64) -> SensorInfo {
    let loop_rate_hz = 1.0 / h_s;
    SensorInfo {
        noise_std: spec.noise_std,
        quantization: spec.quantization,
        sample_interval_s: spec.rate_hz.map(|rate| {
            if rate <= 0.0 || rate >= loop_rate_hz {
                h_s
            } else {
                h_s * (loop_rate_hz / rate).round().max(1.0)
            }
        }),
        rate_noise_std: spec.rate_noise_std,
        rates_measured: spec.rates_measured,
        latency_s: spec.latency_ticks.map(|ticks| f64::from(ticks) * h_s),
    }
}

/// The reference time of a state: its simulated time.
pub fn reference_time_s(state: &PlantState) -> f64 {
    state.sim_time_ns as f64 * 1e-9
}

impl ControlLaw {
    /// The laws of `config` on `scenario`, set up for its `[sensors]` (if any) with the
    /// shipped [`SensingPolicy`].
    pub fn new(config: &ControllerConfig, scenario: &Scenario) -> Result<Self, ConfigError> {
        Self::set_up(config, scenario, &SensingPolicy::default())
    }

    /// [`ControlLaw::new`] with other design choices under a sensor suite (for comparing
    /// them).
    pub fn with_sensing_policy(
        config: &ControllerConfig,
        scenario: &Scenario,
        policy: &SensingPolicy,
    ) -> Result<Self, ConfigError> {
        Self::set_up(config, scenario, policy)
    }

    fn set_up(
        config: &ControllerConfig,
        scenario: &Scenario,
        policy: &SensingPolicy,
    ) -> Result<Self, ConfigError> {
        let input_gain = input_gain_model(config, scenario)?;
        let decoupled = config.b0_mode == InputGainMode::Decoupled;
        let acceleration_cost = match &input_gain {
            Some(model) if decoupled => {
                // A copy: the law's own model keeps no coupling from these probes.
                let mut model = model.clone();
                // The heaviest the task gets: at the start and with each payload held.
                let times = std::iter::once(0.0).chain(scenario.payload.iter().map(|p| p.attach_s));
                let inertias: Vec<_> = times
                    .filter_map(|t| model.coupling(&scenario.initial.q, t).map(|c| c.m))
                    .collect();
                Some(acceleration_costs(&inertias, &scenario.actuator_limits))
            }
            _ => None,
        };
        let sensing = scenario.sensors.as_ref().map(|spec| Sensing {
            info: sensor_info(spec, config.sample_period_s),
            policy: *policy,
            acceleration_cost,
        });
        let build = |kind| {
            let config = ControllerConfig {
                kind,
                ..config.clone()
            };
            let limits = &scenario.actuator_limits;
            match &sensing {
                Some(sensing) => AnyController::for_sensors(&config, limits, sensing),
                None => AnyController::from_config(&config, limits),
            }
        };
        let [a, b, c, d, e, f] = ControllerKind::ALL;
        Ok(Self {
            laws: [
                build(a)?,
                build(b)?,
                build(c)?,
                build(d)?,
                build(e)?,
                build(f)?,
            ],
            active: index_of(config.kind),
            reference: Reference::new(scenario.reference.clone()),
            given: None,
            input_gain,
            decoupled,
            last_seq: None,
            before_prediction: None,
        })
    }

    /// What the active law gets of the nominal model before it reads `state`: the inertia
    /// (`b0_mode = "decoupled"`) or the input gains (`"model"`), and for the computed-torque
    /// PID the restoring forces.
    fn update_input_gains(&mut self, state: &PlantState) {
        let Some(model) = &mut self.input_gain else {
            return;
        };
        let kind = ControllerKind::ALL[self.active];
        if !kind.uses_input_gains() {
            return;
        }
        let time_s = reference_time_s(state);
        let law = &mut self.laws[self.active];
        if self.decoupled {
            if let Some(coupling) = model.coupling(&state.q, time_s) {
                law.set_input_coupling(coupling);
            }
        } else {
            law.set_input_gains(&model.gains(&state.q, time_s));
        }
        if kind == ControllerKind::CtPid {
            law.set_nominal_bias(&model.holding_command(&state.q, time_s));
        }
    }

    /// Tracks `reference` from now on instead of the scenario's (until the next call; `None`
    /// goes back to the scenario's).
    pub fn set_given_reference(&mut self, reference: Option<ReferenceSample>) {
        self.given = reference;
    }

    /// The reference for `state`: the one given, else the scenario's at the state's time.
    fn reference_at(&self, state: &PlantState) -> ReferenceSample {
        match &self.given {
            Some(given) => *given,
            None => self.reference.sample(reference_time_s(state)),
        }
    }

    /// The law that runs.
    pub fn controller(&self) -> &AnyController {
        &self.laws[self.active]
    }

    pub fn kind(&self) -> ControllerKind {
        ControllerKind::ALL[self.active]
    }

    /// Makes `kind` the law that runs, from the next [`ControlLaw::reset`] on (between runs).
    pub fn select(&mut self, kind: ControllerKind) {
        self.active = index_of(kind);
    }

    /// Switches to `kind` mid-run, bumpless: the new law takes over from the measured `state`
    /// so that its step on `state` continues `u_last`, the force commanded last
    /// ([`Controller::take_over`]).
    pub fn switch_to(
        &mut self,
        kind: ControllerKind,
        state: &PlantState,
        u_last: &[f64; CHANNELS],
    ) {
        self.active = index_of(kind);
        self.update_input_gains(state);
        let reference = self.reference_at(state);
        self.laws[self.active].take_over(
            &measurement(state, 1),
            &reference,
            &state.u_applied,
            u_last,
        );
        self.last_seq = Some(state.header.seq);
    }

    /// The command for the period after `last` plus the predictions already made, without a
    /// measurement (DEGRADED): the law steps on `last` with no channel fresh, so its observers
    /// predict over one more period and correct nothing (PID and CFLC, which have none, hold
    /// the measurement and their derivative filters), on the reference of that period, with
    /// `u_held` the input the plant holds. The first prediction after a fresh state keeps a
    /// copy of the law, which [`ControlLaw::end_prediction`] puts back. Allocates nothing: the
    /// laws hold no heap data.
    pub fn predict(
        &mut self,
        last: &PlantState,
        u_held: &[f64; CHANNELS],
        period_ns: u64,
    ) -> Result<LawOutput, NonFiniteInput> {
        if self.before_prediction.is_none() {
            self.before_prediction = Some((self.laws[self.active].clone(), self.last_seq));
        }
        let ahead = self
            .last_seq
            .map_or(1, |seq| seq.saturating_sub(last.header.seq) + 1);
        let mut predicted = *last;
        predicted.header.seq = last.header.seq + ahead;
        predicted.sim_time_ns = last.sim_time_ns + ahead * period_ns;
        predicted.fresh_mask = 0;
        predicted.u_applied = *u_held;
        self.step(&predicted)
    }

    /// A fresh state came after predictions: the law as it was at the last fresh state, so
    /// that its next step predicts and corrects across every period since, exactly as after
    /// states the loop missed. Nothing to do without predictions.
    pub fn end_prediction(&mut self) {
        if let Some((law, seq)) = self.before_prediction.take() {
            self.laws[self.active] = law;
            self.last_seq = seq;
        }
    }

    /// Re-initialises the controller from `state` (bumpless: from the measured state and the
    /// force the plant applied last).
    pub fn reset(&mut self, state: &PlantState) {
        self.before_prediction = None;
        self.update_input_gains(state);
        self.laws[self.active].reset(&measurement(state, 1), &state.u_applied);
        self.last_seq = Some(state.header.seq);
    }

    /// Picks up again after an outage within the run, from `state` (see
    /// [`Controller::resume`]).
    pub fn resume(&mut self, state: &PlantState) {
        self.update_input_gains(state);
        self.laws[self.active].resume(&measurement(state, 1), &state.u_applied);
        self.last_seq = Some(state.header.seq);
    }

    /// The command answering `state`. States the loop missed since the last step count as
    /// periods over which the plant held the input it reports in `u_applied`.
    pub fn step(&mut self, state: &PlantState) -> Result<LawOutput, NonFiniteInput> {
        let reference = self.reference_at(state);
        let seq = state.header.seq;
        let periods = self
            .last_seq
            .filter(|&last| seq > last)
            .map_or(1, |last| u32::try_from(seq - last).unwrap_or(u32::MAX));
        self.update_input_gains(state);
        let output = self.laws[self.active].step(
            &measurement(state, periods),
            &reference,
            &state.u_applied,
        )?;
        self.last_seq = Some(seq);
        Ok(LawOutput { reference, output })
    }
}

/// The nominal model and payload schedule for `b0_mode = "model"`: the config's nominal model
/// file (or the embedded default) and the scenario's payload events.
fn input_gain_model(
    config: &ControllerConfig,
    scenario: &Scenario,
) -> Result<Option<InputGainModel>, ConfigError> {
    if config.b0_mode == InputGainMode::Fixed {
        return Ok(None);
    }
    nominal_model(config, scenario).map(Some)
}

/// The controller's nominal model (the config's model file, or the embedded default) with
/// the scenario's payload schedule: the input gains, and the torques the safe command `hold`
/// holds the arm with.
pub fn nominal_model(
    config: &ControllerConfig,
    scenario: &Scenario,
) -> Result<InputGainModel, ConfigError> {
    let params = match &config.nominal_model {
        Some(path) => auvms_model::load_model(path)?,
        None => auvms_model::default_model(),
    };
    let payloads: Vec<HeldPayload> = scenario
        .payload
        .iter()
        .map(|event| HeldPayload {
            mass_kg: event.mass_kg,
            density_kg_m3: event.density_kg_m3,
            attach_s: event.attach_s,
            detach_s: event.detach_s.unwrap_or(f64::INFINITY),
        })
        .collect();
    Ok(InputGainModel::new(&params, &payloads, &scenario.initial.q))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_NS: u64 = 1_000_000;
    /// Every channel glides at this rate, no force applied: the total disturbance is zero.
    const RATE: f64 = 0.2;

    fn gliding(seq: u64) -> PlantState {
        let t = seq as f64 * PERIOD_NS as f64 * 1e-9;
        PlantState {
            q: [RATE * t; CHANNELS],
            qd: [RATE; CHANNELS],
            ..PlantState::at_rest(1, seq, PERIOD_NS, 0)
        }
    }

    /// The disturbance estimates after stepping on states `1..=last`, skipping `missed`.
    fn estimates(last: u64, missed: &[u64]) -> [f64; CHANNELS] {
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let mut law = ControlLaw::new(&ControllerConfig::default(), &scenario).unwrap();
        law.reset(&gliding(0));
        let mut z3 = [0.0; CHANNELS];
        for seq in (1..=last).filter(|s| !missed.contains(s)) {
            z3 = law.step(&gliding(seq)).unwrap().output.diagnostics.z3;
        }
        z3
    }

    #[test]
    fn states_the_loop_missed_count_as_periods_the_observers_predict_across() {
        const WARM_UP: u64 = 600;
        let steady = estimates(WARM_UP + 3, &[]);
        let with_gap = estimates(WARM_UP + 3, &[WARM_UP + 1, WARM_UP + 2]);
        for i in 0..CHANNELS {
            assert!(
                (with_gap[i] - steady[i]).abs() < 1e-3,
                "channel {i}: z3 {} after the gap, {} without",
                with_gap[i],
                steady[i]
            );
        }
    }
}
