//! The terrain's geometry in one place: the pallet stairs (paper Fig. 4), the seeded rock
//! field, and the paper's two-stage circuit (its lanes and stage boundaries). The MJCF writer
//! builds these boxes; [`CircuitProgress`] judges the leader's progress on the same layout.

use crate::scenario::{Scenario, Terrain};

/// Pallet depth (paper Fig. 4: pallets 55 cm deep, 16 cm bottom, 13 cm top).
pub const PALLET_DEPTH_M: f64 = 0.55;
/// Bottom pallet height.
pub const PALLET_LOW_M: f64 = 0.16;
/// Top pallet height (stacked on a bottom pallet).
pub const PALLET_TOP_M: f64 = 0.13;
/// Stair width.
pub const PALLET_WIDTH_M: f64 = 1.2;
/// The circuit: stairs on lane y = 0 from x = 1.5, the turn at x ≈ 5, rocks on lane y = −2.
pub const CIRCUIT_STAIRS_X_M: f64 = 1.5;
/// The return lane.
pub const CIRCUIT_LANE_B_Y_M: f64 = -2.0;
/// Rock field on the return lane: x range.
pub const CIRCUIT_ROCKS_X_M: [f64; 2] = [0.5, 3.5];
/// Rock height on the circuit.
pub const CIRCUIT_ROCK_HEIGHT_M: f64 = 0.05;

/// One pallet of the stairs: a box standing on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pallet {
    /// Centre along x.
    pub center_x_m: f64,
    /// Centre along y.
    pub center_y_m: f64,
    /// Height of its top above the floor.
    pub height_m: f64,
    /// Half its depth (along x).
    pub half_depth_m: f64,
    /// Half its width (along y).
    pub half_width_m: f64,
}

/// One rock of a rock field: a yawed box standing on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rock {
    /// Centre along x.
    pub center_x_m: f64,
    /// Centre along y.
    pub center_y_m: f64,
    /// Height.
    pub height_m: f64,
    /// Half extents along its own x and y.
    pub half_size_m: [f64; 2],
    /// Heading.
    pub yaw_rad: f64,
}

/// The terrain boxes of a scenario, in the order they are written into the world.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Layout {
    /// Pallets of the stairs.
    pub pallets: Vec<Pallet>,
    /// Rocks.
    pub rocks: Vec<Rock>,
}

/// The terrain of scenario `s`: none on flat ground; the circuit's stairs on lane A and rock
/// field (drawn from the scenario's seed) on lane B.
pub fn layout(s: &Scenario) -> Layout {
    match &s.terrain {
        Terrain::Flat => Layout::default(),
        Terrain::Stairs { start_x_m } => Layout {
            pallets: stairs(*start_x_m, 0.0).to_vec(),
            rocks: Vec::new(),
        },
        Terrain::Rocks {
            start_x_m,
            length_m,
            max_height_m,
        } => Layout {
            pallets: Vec::new(),
            rocks: rock_field(
                s.seed,
                [*start_x_m, start_x_m + length_m],
                0.0,
                *max_height_m,
            ),
        },
        Terrain::Circuit => Layout {
            pallets: stairs(CIRCUIT_STAIRS_X_M, 0.0).to_vec(),
            rocks: rock_field(
                s.seed,
                CIRCUIT_ROCKS_X_M,
                CIRCUIT_LANE_B_Y_M,
                CIRCUIT_ROCK_HEIGHT_M,
            ),
        },
    }
}

/// The stairs from `x0` on lane `y`: a bottom pallet, one stacked on a bottom pallet, a bottom
/// pallet.
pub fn stairs(x0: f64, y: f64) -> [Pallet; 3] {
    let w = PALLET_WIDTH_M / 2.0;
    let d = PALLET_DEPTH_M / 2.0;
    [
        (x0 + d, PALLET_LOW_M),
        (x0 + 3.0 * d, PALLET_LOW_M + PALLET_TOP_M),
        (x0 + 5.0 * d, PALLET_LOW_M),
    ]
    .map(|(cx, h)| Pallet {
        center_x_m: cx,
        center_y_m: y,
        height_m: h,
        half_depth_m: d,
        half_width_m: w,
    })
}

/// Deterministic pseudo-random numbers for the rock field (xorshift64*).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A rock field over `x_range` on lane `y` (1 m wide), 12 rocks a metre, up to `max_h` high,
/// drawn from `seed`.
pub fn rock_field(seed: u64, x_range: [f64; 2], y: f64, max_h: f64) -> Vec<Rock> {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let n = ((x_range[1] - x_range[0]) * 12.0) as usize;
    (0..n)
        .map(|_| {
            let cx = x_range[0] + rng.next() * (x_range[1] - x_range[0]);
            let cy = y + (rng.next() - 0.5) * 1.0;
            let h = max_h * (0.3 + 0.7 * rng.next());
            let (sx, sy) = (0.04 + 0.08 * rng.next(), 0.04 + 0.08 * rng.next());
            let yaw = rng.next() * std::f64::consts::PI;
            Rock {
                center_x_m: cx,
                center_y_m: cy,
                height_m: h,
                half_size_m: [sx, sy],
                yaw_rad: yaw,
            }
        })
        .collect()
}

/// The height of the highest pallet top under (`x`, `y`), or 0 (the floor).
pub fn pallet_height_at(pallets: &[Pallet], x: f64, y: f64) -> f64 {
    pallets
        .iter()
        .filter(|p| {
            (x - p.center_x_m).abs() <= p.half_depth_m && (y - p.center_y_m).abs() <= p.half_width_m
        })
        .map(|p| p.height_m)
        .fold(0.0, f64::max)
}

/// Stage one of the circuit is done: `p` beyond the last pallet, on lane A.
pub fn past_the_stairs(p: [f64; 3]) -> bool {
    p[0] > CIRCUIT_STAIRS_X_M + 3.0 * PALLET_DEPTH_M + 0.4 && p[1].abs() < 0.7
}

/// `p` is on lane B, the rock field's lane (within 0.8 m of its centre line).
pub fn on_lane_b(p: [f64; 3]) -> bool {
    (p[1] - CIRCUIT_LANE_B_Y_M).abs() < 0.8
}

/// Stage two of the circuit is done: `p` back on lane B, before the rock field's start.
pub fn back_past_the_rocks(p: [f64; 3]) -> bool {
    p[0] < CIRCUIT_ROCKS_X_M[0] - 0.2 && on_lane_b(p)
}

/// Progress of the leader along the paper's two-stage circuit: past the stairs on lane A,
/// then back along lane B past the rock field's start, with no robot fallen on the way (a
/// leader dragging itself round on its side does not count).
#[derive(Debug, Clone)]
pub struct CircuitProgress {
    active: bool,
    stairs_done: bool,
    done: bool,
    spoiled: bool,
}

impl CircuitProgress {
    /// Tracks progress when `terrain` is the circuit.
    pub fn new(terrain: &Terrain) -> Self {
        Self {
            active: matches!(terrain, Terrain::Circuit),
            stairs_done: false,
            done: false,
            spoiled: false,
        }
    }

    /// Adds one position of the leader (robot or human's side: the first robot when a human
    /// leads); `anyone_fell`: whether any robot has fallen so far.
    pub fn observe(&mut self, p: [f64; 3], anyone_fell: bool) {
        if !self.active || self.done {
            return;
        }
        if anyone_fell {
            self.spoiled = true;
        }
        if !self.stairs_done && past_the_stairs(p) {
            self.stairs_done = true;
        }
        if self.stairs_done && back_past_the_rocks(p) {
            self.done = true;
        }
    }

    /// None off the circuit; else whether the circuit was completed.
    pub fn completed(&self) -> Option<bool> {
        self.active.then_some(self.done && !self.spoiled)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The leader's route: along lane A past the stairs, round, back along lane B past the rocks.
    fn route() -> Vec<[f64; 3]> {
        let mut r: Vec<[f64; 3]> = (0..60).map(|i| [i as f64 * 0.1, 0.0, 0.35]).collect();
        r.extend((0..60).map(|i| [5.9 - i as f64 * 0.1, -2.0, 0.35]));
        r
    }

    #[test]
    fn the_pallet_height_is_the_highest_top_under_a_point() {
        let p = stairs(CIRCUIT_STAIRS_X_M, 0.0);
        let h = |x| pallet_height_at(&p, x, 0.1);
        assert_eq!(h(1.0), 0.0);
        assert_eq!(h(1.6), PALLET_LOW_M);
        assert_eq!(h(2.3), PALLET_LOW_M + PALLET_TOP_M);
        assert_eq!(h(3.0), PALLET_LOW_M);
        assert_eq!(h(3.3), 0.0);
        assert_eq!(pallet_height_at(&p, 2.3, 0.7), 0.0, "beside the lane");
    }

    #[test]
    fn the_circuit_counts_only_when_walked_round_with_no_fall() {
        let walk = |fall_at: Option<usize>| {
            let mut c = CircuitProgress::new(&Terrain::Circuit);
            for (i, p) in route().into_iter().enumerate() {
                c.observe(p, fall_at.is_some_and(|f| i >= f));
            }
            c.completed()
        };
        assert_eq!(walk(None), Some(true));
        assert_eq!(walk(Some(30)), Some(false), "a fall on the way spoils it");
        assert_eq!(
            walk(Some(119)),
            Some(true),
            "a fall after the finish does not"
        );
        let mut half = CircuitProgress::new(&Terrain::Circuit);
        for p in route().into_iter().take(70) {
            half.observe(p, false);
        }
        assert_eq!(half.completed(), Some(false));
        let flat = CircuitProgress::new(&Terrain::Flat);
        assert_eq!(flat.completed(), None);
    }

    #[test]
    fn the_stage_boundaries_lie_beyond_the_stairs_and_before_the_rocks() {
        let last = stairs(CIRCUIT_STAIRS_X_M, 0.0)[2];
        let stairs_end = last.center_x_m + last.half_depth_m;
        assert!(!past_the_stairs([stairs_end, 0.0, 0.3]));
        assert!(past_the_stairs([stairs_end + 0.41, 0.0, 0.3]));
        let rocks = rock_field(7, CIRCUIT_ROCKS_X_M, CIRCUIT_LANE_B_Y_M, 0.05);
        let first = rocks
            .iter()
            .map(|r| r.center_x_m)
            .fold(f64::INFINITY, f64::min);
        assert!(first >= CIRCUIT_ROCKS_X_M[0]);
        assert!(!back_past_the_rocks([first, CIRCUIT_LANE_B_Y_M, 0.3]));
        assert!(back_past_the_rocks([
            CIRCUIT_ROCKS_X_M[0] - 0.3,
            CIRCUIT_LANE_B_Y_M,
            0.3
        ]));
    }

    #[test]
    fn rocks_follow_the_seed_and_stay_on_their_lane() {
        let a = rock_field(3, [0.5, 3.5], -2.0, 0.05);
        assert_eq!(a.len(), 36);
        assert_eq!(a, rock_field(3, [0.5, 3.5], -2.0, 0.05));
        assert_ne!(a, rock_field(4, [0.5, 3.5], -2.0, 0.05));
        for r in &a {
            assert!((r.center_y_m + 2.0).abs() <= 0.5);
            assert!(r.height_m <= 0.05 && r.height_m >= 0.3 * 0.05);
        }
    }
}
