//! Isothermal mode: every fluid particle is held at T0 (the paper's "all
//! particles at T = 0.4"). Needed for impacts, whose dissipated kinetic energy
//! would otherwise heat the drop past T_c. Without `[thermostat]` the scene
//! runs in energy mode and integrates u. Scene section `[thermostat]`.

#[derive(Clone, Copy, Debug)]
pub struct Thermostat {
    pub temperature: f64,
}

impl Thermostat {
    pub const NAME: &'static str = "thermostat";
}
