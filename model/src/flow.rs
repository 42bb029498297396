//! The cylinder flow coefficients of the links (paper Table 1): a property of the model, read
//! by the simulator's strip loads.

use crate::params::CylinderFlowParams;

/// Paper Table 1 as a function of the Reynolds number.
#[derive(Debug, Clone, PartialEq)]
pub struct CylinderFlow {
    p: CylinderFlowParams,
}

/// Cylinder coefficients at one Reynolds number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowCoefficients {
    pub drag: f64,
    pub lift: f64,
    pub strouhal: f64,
}

impl CylinderFlow {
    pub fn new(p: &CylinderFlowParams) -> Self {
        Self { p: p.clone() }
    }

    /// Subcritical, critical (C_D falling linearly from the subcritical to the
    /// transcritical value: the drag crisis) or transcritical flow.
    pub fn coefficients(&self, reynolds: f64) -> FlowCoefficients {
        let p = &self.p;
        if reynolds < p.subcritical_reynolds_max {
            FlowCoefficients {
                drag: p.drag_coefficient_subcritical,
                lift: p.lift_coefficient_subcritical,
                strouhal: p.strouhal_number_subcritical,
            }
        } else if reynolds < p.critical_reynolds_max {
            let s = (reynolds - p.subcritical_reynolds_max)
                / (p.critical_reynolds_max - p.subcritical_reynolds_max);
            FlowCoefficients {
                drag: p.drag_coefficient_subcritical
                    + s * (p.drag_coefficient_transcritical - p.drag_coefficient_subcritical),
                lift: p.lift_coefficient_supercritical,
                strouhal: p.strouhal_number_subcritical,
            }
        } else {
            FlowCoefficients {
                drag: p.drag_coefficient_transcritical,
                lift: p.lift_coefficient_supercritical,
                strouhal: p.strouhal_number_transcritical,
            }
        }
    }
}
