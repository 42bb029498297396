//! The plant's physical parameters: the model file.
//!
//! Every key is SI (m, kg, s, rad) unless its name says otherwise. The defaults are the file
//! `model/models/default.toml`, embedded in the plant; `docs/model.md` gives the source of
//! every value and the quantities derived from them (added mass, damping). [`ModelParams::validate`]
//! refuses a physically meaningless model (negative mass or length, an inertia that is not
//! positive definite or not realisable by any mass distribution, NaN) and names the key.
//!
//! Frames: the vehicle's body frame has its origin at the vehicle's centre of gravity and
//! geometric centre, x forward, y starboard, z down (Fossen). The arm's base frame is the body
//! frame translated to `arm.mount_position_m`; joint 1 turns about its z axis.

use serde::{Deserialize, Serialize};

use auvms_config::{check_count, check_positive, check_range, ConfigError};

/// The whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelParams {
    pub water: WaterParams,
    pub vehicle: VehicleParams,
    pub arm: ArmParams,
    pub integrator: IntegratorParams,
}

/// The fluid and gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterParams {
    /// Density rho, kg/m^3. Default 1025 (seawater). Allowed: [0, 2000]; 0 means no fluid at
    /// all (no buoyancy, added mass, damping, drag or lift).
    pub density_kg_m3: f64,
    /// Gravitational acceleration g, m/s^2. Default 9.81. Allowed: [0, 30].
    pub gravity_m_s2: f64,
    /// Kinematic viscosity, m^2/s, for the links' Reynolds number. Default 1.05e-6.
    /// Allowed: (0, 1e-2].
    pub kinematic_viscosity_m2_s: f64,
}

/// The vehicle hull: a hovering AUV with a box-shaped envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Mass m, kg. Default 60. Allowed: (0, 1e5].
    pub mass_kg: f64,
    /// Inertia tensor about the centre of gravity in body axes, kg m^2 (symmetric, positive
    /// definite, principal moments obeying the triangle inequality). Default
    /// diag(3.368, 3.553, 6.244).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Envelope length, width, height (x, y, z), m: sets the drag areas and the equivalent
    /// spheroid's length. Default [0.9, 0.79, 0.249]. Allowed: each in (0, 100].
    pub size_m: [f64; 3],
    /// Displaced volume, m^3: buoyancy `B = rho g V` and the equivalent spheroid's volume.
    /// Default 60 / 1025 = 0.058536585... (neutral in seawater). Allowed: (0, 1e3].
    pub displaced_volume_m3: f64,
    /// Centre of buoyancy relative to the centre of gravity, body frame, m. Default
    /// [0, 0, -0.02] (0.02 m above). Allowed: each in [-10, 10].
    pub center_of_buoyancy_m: [f64; 3],
    /// Added roll inertia as a fraction of the roll inertia of the displaced water (the hull's
    /// mass distribution filled with water): `A_44 = r44 I_xx rho V / m`, which is
    /// remus100.py's `r44 I_xx` for a neutrally buoyant hull and zero without water (a spheroid
    /// has none in potential flow). Default 0.3. Allowed: [0, 10].
    pub roll_added_inertia_ratio: f64,
    /// Quadratic drag coefficient of the box, used on all faces. Default 1.1. Allowed: [0, 10].
    pub drag_coefficient: f64,
    /// Linear damping time constants in surge, sway, heave and yaw, s: `D_ii = M_ii / T_i`
    /// with `M_ii` rigid plus added. Given for rho = 1025 kg/m^3; the linear damping scales
    /// with rho (it is skin friction). Default [5, 5, 5, 5]. Allowed: each in (0, inf];
    /// `inf` turns that damping off.
    pub linear_damping_time_constants_s: [f64; 4],
    /// Linear damping ratios in roll and pitch, `D_ii = 2 zeta_i w_i M_ii` with the restoring
    /// natural frequency `w_i = sqrt(W BG_z / M_ii)`. Default [0.3, 0.8]. Allowed: [0, 10].
    pub roll_pitch_damping_ratios: [f64; 2],
}

/// The manipulator: three revolute joints, cylindrical links.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Position of the arm's base (joint 1's axis origin) in the body frame, m. Default
    /// [0.3, 0, 0.12]. Allowed: each in [-10, 10].
    pub mount_position_m: [f64; 3],
    /// Strips per link for the drag and lift integrals. Default 8. Allowed: 1..=64.
    pub strips_per_link: usize,
    /// Flow coefficients of a cylinder by Reynolds number (paper Table 1).
    pub flow: CylinderFlowParams,
    /// The three links, base to end effector.
    pub links: [LinkParams; 3],
}

/// One link: its joint (standard DH, `Rz(theta) Tz(d) Tx(a) Rx(alpha)`) and its cylinder,
/// which runs from joint i's axis to joint i+1's (the end effector for the last link).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkParams {
    /// DH link length a, m. Defaults 0, 0.29, 0.29. Allowed: [0, 10].
    pub dh_a_m: f64,
    /// DH link twist alpha, rad. Defaults pi/2, 0, 0. Allowed: [-2 pi, 2 pi].
    pub dh_alpha_rad: f64,
    /// DH link offset d, m. Defaults 0.17, 0, 0. Allowed: [-10, 10]; the link's length
    /// `sqrt(a^2 + d^2)` must be positive.
    pub dh_d_m: f64,
    /// Joint angle at which the DH theta is zero, rad (theta_DH = q + offset). Default 0.
    /// Allowed: [-2 pi, 2 pi].
    #[serde(default)]
    pub dh_theta_offset_rad: f64,
    /// Mass, kg, spread uniformly over the cylinder. Defaults 4.2, 1.0, 1.0. Allowed: (0, 1e3].
    pub mass_kg: f64,
    /// Cylinder radius, m: buoyancy `rho g pi r^2 L`, added mass and drag. Defaults
    /// 0.08759..., 0.03272..., 0.03272... (neutrally buoyant). Allowed: (0, 1].
    pub radius_m: f64,
    /// Added mass along the link's axis as a fraction of the displaced water's mass `rho V`
    /// (for the neutrally buoyant default links the same as a fraction of the link's mass;
    /// zero without water). Default 0.1.
    /// Allowed: [0, 10].
    pub axial_added_mass_ratio: f64,
}

/// Paper Table 1: drag coefficient, lift coefficient and Strouhal number of a cylinder in
/// cross-flow, by Reynolds number `Re = |v_n| 2r / nu`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderFlowParams {
    /// Upper Re of subcritical flow. Default 2e5. Allowed: (0, 1e9].
    pub subcritical_reynolds_max: f64,
    /// Upper Re of critical flow (transcritical above). Default 5e5. Allowed: above the
    /// subcritical limit, up to 1e9.
    pub critical_reynolds_max: f64,
    /// Drag coefficient C_D in subcritical flow. Default 1.0. Allowed: [0, 10].
    pub drag_coefficient_subcritical: f64,
    /// C_D in transcritical flow; in critical flow C_D falls linearly in Re from the
    /// subcritical to this value (the drag crisis). Default 0.4. Allowed: [0, 10].
    pub drag_coefficient_transcritical: f64,
    /// Lift amplitude C_L in subcritical flow (Table 1's range is [0.3, 0.6]). Default 0.45.
    /// Allowed: [0, 10].
    pub lift_coefficient_subcritical: f64,
    /// C_L in critical and transcritical flow. Default 0.6. Allowed: [0, 10].
    pub lift_coefficient_supercritical: f64,
    /// Strouhal number St in subcritical and critical flow. Default 0.2. Allowed: [0, 1].
    pub strouhal_number_subcritical: f64,
    /// St in transcritical flow. Default 0.28. Allowed: [0, 1].
    pub strouhal_number_transcritical: f64,
}

/// Numerical integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorParams {
    /// Control period: one `step` advances this much, s. Default 0.001. Allowed: [1e-5, 0.1].
    pub period_s: f64,
    /// RK4 sub-steps per period. Default 1 (`docs/model.md` gives the convergence check).
    /// Allowed: 1..=1000.
    pub substeps: usize,
}

impl ModelParams {
    /// Checks every value against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let w = &self.water;
        check_range("water.density_kg_m3", w.density_kg_m3, 0.0, 2000.0)?;
        check_range("water.gravity_m_s2", w.gravity_m_s2, 0.0, 30.0)?;
        check_positive(
            "water.kinematic_viscosity_m2_s",
            w.kinematic_viscosity_m2_s,
            1e-2,
        )?;
        self.vehicle.validate()?;
        self.arm.validate()?;
        let i = &self.integrator;
        check_range("integrator.period_s", i.period_s, 1e-5, 0.1)?;
        check_count("integrator.substeps", i.substeps, 1, 1000)
    }
}

impl VehicleParams {
    fn validate(&self) -> Result<(), ConfigError> {
        check_positive("vehicle.mass_kg", self.mass_kg, 1e5)?;
        check_inertia("vehicle.inertia_kg_m2", &self.inertia_kg_m2)?;
        for (k, v) in self.size_m.iter().enumerate() {
            check_positive(&format!("vehicle.size_m[{k}]"), *v, 100.0)?;
        }
        check_positive("vehicle.displaced_volume_m3", self.displaced_volume_m3, 1e3)?;
        for (k, v) in self.center_of_buoyancy_m.iter().enumerate() {
            check_range(
                &format!("vehicle.center_of_buoyancy_m[{k}]"),
                *v,
                -10.0,
                10.0,
            )?;
        }
        check_range(
            "vehicle.roll_added_inertia_ratio",
            self.roll_added_inertia_ratio,
            0.0,
            10.0,
        )?;
        check_range("vehicle.drag_coefficient", self.drag_coefficient, 0.0, 10.0)?;
        for (k, v) in self.linear_damping_time_constants_s.iter().enumerate() {
            let key = format!("vehicle.linear_damping_time_constants_s[{k}]");
            if v.is_nan() || *v <= 0.0 {
                return Err(ConfigError::invalid(
                    key,
                    v,
                    "allowed: a time constant in (0, inf] s (inf: no linear damping)",
                ));
            }
        }
        for (k, v) in self.roll_pitch_damping_ratios.iter().enumerate() {
            check_range(
                &format!("vehicle.roll_pitch_damping_ratios[{k}]"),
                *v,
                0.0,
                10.0,
            )?;
        }
        Ok(())
    }
}

impl ArmParams {
    fn validate(&self) -> Result<(), ConfigError> {
        for (k, v) in self.mount_position_m.iter().enumerate() {
            check_range(&format!("arm.mount_position_m[{k}]"), *v, -10.0, 10.0)?;
        }
        check_count("arm.strips_per_link", self.strips_per_link, 1, 64)?;
        self.flow.validate()?;
        for (i, link) in self.links.iter().enumerate() {
            link.validate(&format!("arm.links[{i}]"))?;
        }
        Ok(())
    }
}

impl LinkParams {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let two_pi = 2.0 * std::f64::consts::PI;
        check_range(&key("dh_a_m"), self.dh_a_m, 0.0, 10.0)?;
        check_range(&key("dh_alpha_rad"), self.dh_alpha_rad, -two_pi, two_pi)?;
        check_range(&key("dh_d_m"), self.dh_d_m, -10.0, 10.0)?;
        check_range(
            &key("dh_theta_offset_rad"),
            self.dh_theta_offset_rad,
            -two_pi,
            two_pi,
        )?;
        if self.length_m() < 1e-6 {
            return Err(ConfigError::invalid(
                key("dh_d_m"),
                self.dh_d_m,
                "allowed: a link of positive length, sqrt(dh_a_m^2 + dh_d_m^2) >= 1e-6 m",
            ));
        }
        check_positive(&key("mass_kg"), self.mass_kg, 1e3)?;
        check_positive(&key("radius_m"), self.radius_m, 1.0)?;
        check_range(
            &key("axial_added_mass_ratio"),
            self.axial_added_mass_ratio,
            0.0,
            10.0,
        )
    }

    /// Length of the link's cylinder, `sqrt(a^2 + d^2)`, m.
    pub fn length_m(&self) -> f64 {
        self.dh_a_m.hypot(self.dh_d_m)
    }
}

impl CylinderFlowParams {
    fn validate(&self) -> Result<(), ConfigError> {
        let key = |k: &str| format!("arm.flow.{k}");
        check_positive(
            &key("subcritical_reynolds_max"),
            self.subcritical_reynolds_max,
            1e9,
        )?;
        if !(self.critical_reynolds_max > self.subcritical_reynolds_max
            && self.critical_reynolds_max <= 1e9)
        {
            return Err(ConfigError::invalid(
                key("critical_reynolds_max"),
                self.critical_reynolds_max,
                format!(
                    "allowed: a finite number in ({}, 1e9] (above subcritical_reynolds_max)",
                    self.subcritical_reynolds_max
                ),
            ));
        }
        for (name, v, max) in [
            (
                "drag_coefficient_subcritical",
                self.drag_coefficient_subcritical,
                10.0,
            ),
            (
                "drag_coefficient_transcritical",
                self.drag_coefficient_transcritical,
                10.0,
            ),
            (
                "lift_coefficient_subcritical",
                self.lift_coefficient_subcritical,
                10.0,
            ),
            (
                "lift_coefficient_supercritical",
                self.lift_coefficient_supercritical,
                10.0,
            ),
            (
                "strouhal_number_subcritical",
                self.strouhal_number_subcritical,
                1.0,
            ),
            (
                "strouhal_number_transcritical",
                self.strouhal_number_transcritical,
                1.0,
            ),
        ] {
            check_range(&key(name), v, 0.0, max)?;
        }
        Ok(())
    }
}

/// Checks that `value` is finite and in `(0, max]`.
/// An inertia tensor must be finite, symmetric, positive definite, and realisable by a
/// non-negative mass distribution: its principal moments obey the triangle inequality, which
/// is the same as `tr(I)/2 * 1 - I` being positive semi-definite.
fn check_inertia(key: &str, inertia: &[[f64; 3]; 3]) -> Result<(), ConfigError> {
    for (r, row) in inertia.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            check_range(&format!("{key}[{r}][{c}]"), *v, -1e6, 1e6)?;
        }
    }
    let scale = inertia
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    for (r, c) in [(0, 1), (0, 2), (1, 2)] {
        if (inertia[r][c] - inertia[c][r]).abs() > 1e-9 * scale.max(1.0) {
            return Err(ConfigError::invalid(
                format!("{key}[{r}][{c}]"),
                inertia[r][c],
                format!(
                    "allowed: a symmetric tensor (element [{c}][{r}] is {})",
                    inertia[c][r]
                ),
            ));
        }
    }
    if !leading_minors_positive(inertia, 0.0) {
        return Err(ConfigError::invalid(
            key,
            format!("{inertia:?}"),
            "allowed: a positive-definite tensor (every leading principal minor > 0)",
        ));
    }
    let half_trace = 0.5 * (inertia[0][0] + inertia[1][1] + inertia[2][2]);
    let mut second_moment = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            second_moment[r][c] = if r == c { half_trace } else { 0.0 } - inertia[r][c];
        }
    }
    // Positive semi-definite, with a little slack for a thin rod or a flat plate.
    if !semi_definite(&second_moment, 1e-9 * scale.max(1.0)) {
        return Err(ConfigError::invalid(
            key,
            format!("{inertia:?}"),
            "allowed: principal moments obeying the triangle inequality (I1 + I2 >= I3)",
        ));
    }
    Ok(())
}

fn leading_minors_positive(m: &[[f64; 3]; 3], floor: f64) -> bool {
    let d1 = m[0][0];
    let d2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    d1 > floor && d2 > floor && det3(m) > floor
}

/// Semi-definiteness of a symmetric 3x3 needs every principal minor (not only the leading
/// ones) to be non-negative; `tol` (same unit as `m`) absorbs rounding.
fn semi_definite(m: &[[f64; 3]; 3], tol: f64) -> bool {
    let diag_ok = (0..3).all(|i| m[i][i] >= -tol);
    let pairs_ok = [(0, 1), (0, 2), (1, 2)]
        .iter()
        .all(|&(i, j)| m[i][i] * m[j][j] - m[i][j] * m[j][i] >= -tol * tol.max(1.0));
    diag_ok && pairs_ok && det3(m) >= -tol * tol.max(1.0).powi(2)
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}
