//! Touch-down tracking of the four feet with blind stepping: early touch-down (a swing foot
//! that finds the ground before its scheduled touch-down is held there), late touch-down (a foot
//! still in the air at its scheduled touch-down keeps searching downwards), and the stumble
//! reflex (a foot that hits the face of a step backs off and rises clear of it).

use nalgebra::{Vector2, Vector3};

/// A foot still in the air at its scheduled touch-down searches downwards at this speed…
pub(super) const LATE_SEARCH_SPEED_M_S: f64 = 0.4;
/// …for at most this long, then it is taken as standing.
pub(super) const LATE_SEARCH_MAX_S: f64 = 0.5;
/// A swing foot touching something after this much of its swing…
const STUMBLE_MIN_PROGRESS: f64 = 0.1;
/// …at least this far above its lift-off…
const STUMBLE_MIN_RISE_M: f64 = 0.03;
/// …at least this far (horizontally) from its path point…
const STUMBLE_LAG_M: f64 = 0.03;
/// …and not more than this above that point has hit the face of a step.
const STUMBLE_ABOVE_PATH_M: f64 = 0.01;
/// It backs off the face this far…
const STUMBLE_BACK_OFF_M: f64 = 0.02;
/// …and counts as clear once out of contact this far above the point of contact…
const STUMBLE_RISE_M: f64 = 0.05;
/// …aiming this much higher still.
const STUMBLE_AIM_ABOVE_M: f64 = 0.02;

/// Per leg, what the foot has met since its lift-off.
#[derive(Debug, Clone)]
pub(super) struct TouchDowns {
    /// Per leg: where the swing foot touched down before its scheduled touch-down.
    pub(super) early_touch: [Option<Vector3<f64>>; 4],
    /// Per leg: the foot has touched the ground since its last lift-off.
    pub(super) touched: [bool; 4],
    /// Per leg: the last swing target (where a late foot keeps searching downwards).
    pub(super) swing_target: [Vector3<f64>; 4],
    /// Per leg: where the swing foot stumbled on the face of a step this swing, until it has
    /// risen clear of it.
    stumble: [Option<Vector3<f64>>; 4],
}

impl Default for TouchDowns {
    fn default() -> Self {
        Self {
            early_touch: [None; 4],
            touched: [true; 4],
            swing_target: [Vector3::zeros(); 4],
            stumble: [None; 4],
        }
    }
}

impl TouchDowns {
    /// The foot reference of a late `leg`, `into` seconds into its search: straight down from
    /// its last swing target.
    pub(super) fn late_reference(&self, leg: usize, into: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut p = self.swing_target[leg];
        p.z -= LATE_SEARCH_SPEED_M_S * into;
        let v = Vector3::new(0.0, 0.0, -LATE_SEARCH_SPEED_M_S);
        (p, v)
    }

    /// `leg` stands by the schedule: it is on the ground.
    pub(super) fn stance(&mut self, leg: usize) {
        self.touched[leg] = true;
        self.early_touch[leg] = None;
    }

    /// The foot reference of `leg` in swing at `progress`, from its spline point `p_nom`, `v_nom`
    /// and the foot at `foot` (in contact: `contact`), after updating its touch-down state.
    /// Without `searches` (no blind stepping) the foot always follows the spline.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn swing_reference(
        &mut self,
        leg: usize,
        progress: f64,
        searches: bool,
        contact: bool,
        lift_off: &Vector3<f64>,
        (p_nom, v_nom): (Vector3<f64>, Vector3<f64>),
        foot: Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        if progress < STUMBLE_MIN_PROGRESS {
            self.stumble[leg] = None;
        } else if searches
            && contact
            && self.early_touch[leg].is_none()
            && self.stumble[leg].is_none()
            && hits_a_face(lift_off, &p_nom, &foot)
        {
            self.stumble[leg] = Some(foot);
        }
        if let Some(at) = self.stumble[leg] {
            if !contact && foot.z > at.z + STUMBLE_RISE_M {
                self.stumble[leg] = None;
            }
        }
        if progress < 0.5 {
            self.touched[leg] = false;
            self.early_touch[leg] = None;
        } else if searches
            && contact
            && self.early_touch[leg].is_none()
            && self.stumble[leg].is_none()
        {
            self.touched[leg] = true;
            self.early_touch[leg] = Some(foot);
        }
        match (self.early_touch[leg], self.stumble[leg]) {
            // Early touch-down: hold the foot where it found the ground.
            (Some(p), _) => (p, Vector3::zeros()),
            // Stumble reflex: back off the face and straight up until clear of it.
            (None, Some(at)) => {
                let back = (lift_off.xy() - at.xy())
                    .try_normalize(1e-9)
                    .unwrap_or_else(Vector2::zeros);
                let xy = at.xy() + STUMBLE_BACK_OFF_M * back;
                // Aim a little above the height at which it counts as clear.
                let z = at.z + STUMBLE_RISE_M + STUMBLE_AIM_ABOVE_M;
                (Vector3::new(xy.x, xy.y, z), Vector3::zeros())
            }
            (None, None) => (p_nom, v_nom),
        }
    }
}

/// Whether a swing foot at `foot` that touches something has hit the face of a step: it is
/// above the ground it lifted off from (`lift_off`), held back from its path point `path`, and
/// not above that path (a foot landing on a step comes down on it from above).
pub(super) fn hits_a_face(
    lift_off: &Vector3<f64>,
    path: &Vector3<f64>,
    foot: &Vector3<f64>,
) -> bool {
    foot.z > lift_off.z + STUMBLE_MIN_RISE_M
        && (path.xy() - foot.xy()).norm() > STUMBLE_LAG_M
        && path.z > foot.z - STUMBLE_ABOVE_PATH_M
}
