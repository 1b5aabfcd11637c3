//! The optimal band of time to goal, computed from the model (arena.md "What is measured").
//!
//! For a goal tile: the robot's centre starts anywhere on the reachable part of the home
//! tile, facing the lamp (the protocol orients it so), turns on the spot to face the goal
//! (at the turning rate; *choice*: the motor lag's start-up loss and coasting cancel), then
//! drives in a straight line from rest at the forward speed through the first-order motor
//! lag until its centre enters the goal tile, and the monitor reports it after its latency.
//! - **lo**: the nearest start and goal points (the two rectangles' closest pair) plus the
//!   shortest monitor latency;
//! - **hi**: the farthest start (a corner of the home region; the distance to a convex set
//!   is convex, so its maximum is at a corner) to its nearest goal point, plus the longest
//!   monitor latency.
//!
//! *Choice*: the turn toward the goal is costed as a turn on the spot at `turn_radps` even
//! when the learner's turns are arcs (`turn = "arc"`): the angle from the lamp bearing to
//! the goal is at most about 15° from home, so an arc (0.77 rad/s while moving at 0.2 m/s)
//! changes the band by a fraction of a second, and the band keeps one definition across
//! both kinds of turn.
//!
//! Black and white are mirror images about x = 1.35, so the band is the same for both.
use crate::config::{latency_bounds, SimConfig};
use crate::geom::{reachable_rect, Rect, LAMP_XY};
use msgs::Tile;

fn nearest_in(r: &Rect, p: (f64, f64)) -> (f64, f64) {
    (p.0.clamp(r.x0, r.x1), p.1.clamp(r.y0, r.y1))
}

/// Time, s, to cover `d` metres from rest at speed `v` through a first-order lag `tau`:
/// the root of `v (t - τ (1 - e^{-t/τ})) = d` (bisection; the left side is increasing).
pub fn drive_time_s(d: f64, v: f64, tau: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let s = |t: f64| v * (t - tau * (1.0 - (-t / tau).exp()));
    let (mut lo, mut hi) = (0.0, d / v + tau + 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if s(mid) < d {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn leg_time(sim: &SimConfig, p: (f64, f64), q: (f64, f64)) -> f64 {
    let ph = &sim.physics;
    let to_lamp = (LAMP_XY.1 - p.1).atan2(LAMP_XY.0 - p.0);
    let to_goal = (q.1 - p.1).atan2(q.0 - p.0);
    let turn = crate::geom::wrap_angle(to_goal - to_lamp).abs() / ph.turn_radps;
    let d = ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt();
    turn + drive_time_s(d, ph.forward_mps, ph.motor_tau_s)
}

/// The optimal band `(lo, hi)` of time to goal, s, for reaching `goal` from home.
pub fn optimal_band_for(sim: &SimConfig, goal: Tile) -> (f64, f64) {
    let (Some(h), Some(g)) = (reachable_rect(Tile::Home), reachable_rect(goal)) else {
        return (0.0, 0.0);
    };
    let (lat_lo, lat_hi) = latency_bounds(&sim.monitor);
    // Closest pair of two axis-aligned rectangles: per axis, the gap's end points.
    let axis = |a0: f64, a1: f64, b0: f64, b1: f64| -> (f64, f64) {
        if a1 < b0 {
            (a1, b0)
        } else if b1 < a0 {
            (a0, b1)
        } else {
            let m = 0.5 * (a0.max(b0) + a1.min(b1));
            (m, m)
        }
    };
    let (px, qx) = axis(h.x0, h.x1, g.x0, g.x1);
    let (py, qy) = axis(h.y0, h.y1, g.y0, g.y1);
    let lo = leg_time(sim, (px, py), (qx, qy)) + lat_lo;
    let corners = [(h.x0, h.y0), (h.x0, h.y1), (h.x1, h.y0), (h.x1, h.y1)];
    let far = corners
        .iter()
        .map(|&p| {
            let q = nearest_in(&g, p);
            ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2), p, q)
        })
        .fold((f64::NEG_INFINITY, (0.0, 0.0), (0.0, 0.0)), |a, b| if b.0 > a.0 { b } else { a });
    let hi = leg_time(sim, far.1, far.2) + lat_hi;
    (lo, hi)
}

/// The optimal band of the one-objective task (goal: the black tile).
pub fn optimal_band(sim: &SimConfig) -> (f64, f64) {
    optimal_band_for(sim, Tile::Black)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_time_includes_the_lag() {
        // Long drives lose τ: t ≈ d/v + τ.
        let t = drive_time_s(1.5, 0.3, 0.1);
        assert!((t - 5.1).abs() < 1e-6, "{t}");
    }

    #[test]
    fn band_by_hand() {
        let sim = SimConfig::default();
        let (lo, hi) = optimal_band(&sim);
        // Nearest: (1.08, 0.54) → (1.08, 2.16): 1.62 m north, after turning from the lamp
        // bearing (the lamp is 0.27 m east and 2.16 m north) by atan(0.27/2.16).
        let lo_hand = (0.27f64 / 2.16).atan() / 1.5 + 1.62 / 0.3 + 0.1 + 0.15;
        assert!((lo - lo_hand).abs() < 1e-3, "lo {lo} vs {lo_hand}");
        // Farthest: corner (1.62, 0.15) → (1.08, 2.16).
        let p = (1.62f64, 0.15f64);
        let d = ((1.08 - p.0).powi(2) + (2.16 - p.1).powi(2)).sqrt();
        let turn = ((2.16 - p.1).atan2(1.08 - p.0) - (2.70 - p.1).atan2(1.35 - p.0)).abs() / 1.5;
        let hi_hand = turn + d / 0.3 + 0.1 + 1.4;
        assert!((hi - hi_hand).abs() < 1e-3, "hi {hi} vs {hi_hand}");
        let (wl, wh) = optimal_band_for(&sim, Tile::White);
        assert!((wl - lo).abs() < 1e-9 && (wh - hi).abs() < 1e-9);
    }
}
