//! The controller's shipped input gains agree with this model (the control crate ships them as
//! numbers, since it never links the simulator).

#[test]
fn default_b0_is_the_models_at_the_task1_start() {
    let scenario = auvms_scenario::load_scenario("task1").unwrap();
    let model_b0 = plant_sim::nominal_b0(&plant_sim::default_model(), &scenario.initial.q);
    for (i, (shipped, model)) in auvms_control::config::DEFAULT_B0
        .iter()
        .zip(model_b0)
        .enumerate()
    {
        assert!(
            ((shipped - model) / model).abs() < 1e-5,
            "channel {i}: shipped b0 {shipped}, model {model}"
        );
    }
}
