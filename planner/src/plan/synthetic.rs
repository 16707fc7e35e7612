//! Seeded synthetic planning instances: a star-shaped polygon with many sides and a large
//! mixed fleet, for the planner's benchmark and its tests at scale. The same seed gives the
//! same instance on every machine (a SplitMix64 stream, no outside generator).

use std::f64::consts::TAU;

use barrier::{DefenderParams, IntruderLimits, Polygon, PolygonError, Vec2};

use crate::DefenderSpec;

/// A polygon, the intruder's limits and a fleet without placements.
#[derive(Debug, Clone)]
pub struct Instance {
    pub polygon: Polygon,
    pub limits: IntruderLimits,
    pub fleet: Vec<DefenderSpec>,
}

/// SplitMix64: small, fast and good enough to spread test instances.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `defenders` defenders (`v_D` uniform in `[3, 9.5]`, `s` in `[0.02, 0.1]`, against
/// `v_A = 10`, `ε = 0.001`) and a star-shaped polygon with `sides` vertices, scaled so that
/// the fleet's total capacity is `supply` times the perimeter. Vertices sit at jittered,
/// increasing angles, on a wavy radius with noise of the order of one side, so the side
/// lengths vary by a few times.
///
/// Fails only if the random vertices happen to be degenerate (three almost collinear).
pub fn instance(seed: u64, sides: usize, defenders: usize, supply: f64) -> Result<Instance, PolygonError> {
    let mut rng = SplitMix(seed);
    let limits = IntruderLimits::new(10.0, 0.001).expect("v_A = 10 and eps = 0.001 are valid limits");
    let fleet: Vec<DefenderSpec> = (0..defenders)
        .map(|k| {
            let (v_d, s) = (rng.uniform(3.0, 9.5), rng.uniform(0.02, 0.1));
            let params =
                DefenderParams::new(v_d, s, &limits).expect("v_D <= 9.5 < v_A and s >= 0.02 are valid");
            DefenderSpec::new(format!("r{k}"), params)
        })
        .collect();
    let capacity: f64 = fleet.iter().filter_map(|d| d.params.capacity(&limits)).sum();
    let step = TAU / sides as f64;
    let unit: Vec<Vec2> = (0..sides)
        .map(|k| {
            let angle = step * (k as f64 + rng.uniform(0.1, 0.9));
            let radius = 1.0 + 0.1 * (5.0 * angle).sin() + step * rng.uniform(-0.5, 0.5);
            Vec2::new(angle.cos(), angle.sin()) * radius
        })
        .collect();
    let unit_perimeter: f64 = (0..sides).map(|k| (unit[(k + 1) % sides] - unit[k]).norm()).sum();
    let scale = capacity / (supply * unit_perimeter);
    let polygon = Polygon::new(unit.iter().map(|v| v * scale).collect())?;
    Ok(Instance { polygon, limits, fleet })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_instance_and_the_supply_is_as_asked() {
        let a = instance(7, 50, 120, 1.5).unwrap();
        let b = instance(7, 50, 120, 1.5).unwrap();
        assert_eq!(a.polygon, b.polygon);
        assert_eq!(a.fleet, b.fleet);
        let capacity: f64 = a.fleet.iter().filter_map(|d| d.params.capacity(&a.limits)).sum();
        assert!((capacity / a.polygon.perimeter_length() - 1.5).abs() < 1e-9);
    }
}
