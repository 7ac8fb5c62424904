//! The van der Waals equation of state split into a short-range repulsive part
//! (kernel h) and a long-range attractive part (kernel H), docs/model.md §3.

/// Material constants of the vdW fluid (reduced units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VdwEos {
    /// Attraction parameter a (paper: 2).
    pub a: f64,
    /// Excluded volume b (paper: 0.5); the pole is at rho = 1/b.
    pub b: f64,
    /// Boltzmann constant k (paper: 1).
    pub k: f64,
    /// `material.continued_above` as a fraction of the pole 1/b (docs/model.md
    /// §3, the continued EOS): above rho_x = fraction / b the repulsive factor
    /// 1/(1 - b rho) goes on as its tangent at rho_x, so the pole cannot be
    /// reached. None: the paper's EOS.
    pub continued_above: Option<f64>,
}

impl VdwEos {
    /// The repulsive factor f(rho) = 1/(1 - b rho) and its slope df/drho; above
    /// rho_x (`continued_above`) the tangent at rho_x: value and slope match there.
    #[inline]
    pub fn repulsive_factor(&self, rho: f64) -> (f64, f64) {
        match self.continued_above {
            Some(fraction) if rho > fraction / self.b => {
                let rho_x = fraction / self.b;
                let one_minus = 1.0 - fraction;
                let slope = self.b / (one_minus * one_minus);
                (1.0 / one_minus + slope * (rho - rho_x), slope)
            }
            _ => {
                let one_minus = 1.0 - self.b * rho;
                (1.0 / one_minus, self.b / (one_minus * one_minus))
            }
        }
    }

    /// Short-range repulsive pressure p_s = rho k T f(rho), f = 1/(1 - b rho)
    /// (continued linearly above rho_x when `continued_above` is set).
    #[inline]
    pub fn repulsive_pressure(&self, rho: f64, temperature: f64) -> f64 {
        match self.continued_above {
            // The paper's arithmetic, bit for bit, below rho_x and without the option.
            Some(fraction) if rho > fraction / self.b => rho * self.k * temperature * self.repulsive_factor(rho).0,
            _ => rho * self.k * temperature / (1.0 - self.b * rho),
        }
    }

    /// Long-range attractive pressure p_L = -a rhoL^2.
    #[inline]
    pub fn attractive_pressure(&self, rho_long: f64) -> f64 {
        -self.a * rho_long * rho_long
    }

    /// Full vdW pressure with one density for both parts (bulk fluid).
    pub fn pressure(&self, rho: f64, temperature: f64) -> f64 {
        self.repulsive_pressure(rho, temperature) + self.attractive_pressure(rho)
    }

    /// Squared sound speed dp_s/drho + dp_L/drho, clipped at zero (docs/model.md §21).
    #[inline]
    pub fn sound_speed_sq(&self, rho: f64, temperature: f64) -> f64 {
        let c2 = match self.continued_above {
            Some(fraction) if rho > fraction / self.b => {
                // d(rho k T f)/drho = k T (f + rho f').
                let (f, slope) = self.repulsive_factor(rho);
                self.k * temperature * (f + rho * slope) - 2.0 * self.a * rho
            }
            _ => {
                let one_minus = 1.0 - self.b * rho;
                self.k * temperature / (one_minus * one_minus) - 2.0 * self.a * rho
            }
        };
        c2.max(0.0)
    }

    /// Critical temperature T_c = 8a / (27 b k).
    pub fn critical_temperature(&self) -> f64 {
        8.0 * self.a / (27.0 * self.b * self.k)
    }

    /// Critical density rho_c = 1 / (3b).
    pub fn critical_density(&self) -> f64 {
        1.0 / (3.0 * self.b)
    }

    /// The density at which a run stops (`run.density_limit` = `limit`): limit/b
    /// near the pole; with the continued EOS, which has no pole, 2 limit/b
    /// (twice the pole's density: particles piled onto each other).
    pub fn density_stop(&self, limit: f64) -> f64 {
        match self.continued_above {
            Some(_) => 2.0 * limit / self.b,
            None => limit / self.b,
        }
    }

    /// The density of the pole, 1/b, where p_s diverges.
    pub fn pole_density(&self) -> f64 {
        1.0 / self.b
    }

    /// Liquid-side spinodal density at temperature T (where dp/drho = 0 on the
    /// dense branch), or None above T_c. Found by bisection between rho_c and 1/b.
    pub fn liquid_spinodal(&self, temperature: f64) -> Option<f64> {
        if temperature >= self.critical_temperature() {
            return None;
        }
        let dpdrho = |rho: f64| {
            let one_minus = 1.0 - self.b * rho;
            self.k * temperature / (one_minus * one_minus) - 2.0 * self.a * rho
        };
        // dp/drho < 0 just above rho_c below T_c and -> +inf at the pole.
        bisect(dpdrho, self.critical_density(), self.pole_density() * (1.0 - 1e-12))
    }

    /// Density of the free liquid at zero pressure, p(rho, T) = 0 on the
    /// dense branch: the density a drop in vacuum relaxes to (1.7746 at T 0.4).
    pub fn zero_pressure_liquid_density(&self, temperature: f64) -> Option<f64> {
        let spinodal = self.liquid_spinodal(temperature)?;
        let p = |rho: f64| self.pressure(rho, temperature);
        if p(spinodal) > 0.0 {
            // Above this temperature the liquid cannot sit at zero pressure.
            return None;
        }
        bisect(p, spinodal, self.pole_density() * (1.0 - 1e-12))
    }
}

/// Specific heat of the vdW fluid at constant volume, c_v = (d/2) k, in
/// `dimension` dimensions (docs/model.md §5). The one formula: the physics
/// pipeline and validation's step-limit estimate both call it.
#[inline]
pub fn heat_capacity(dimension: usize, k: f64) -> f64 {
    0.5 * dimension as f64 * k
}

/// Root of a function with f(lo) < 0 < f(hi) by bisection to machine precision.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> Option<f64> {
    if !(f(lo) <= 0.0 && f(hi) >= 0.0) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}
