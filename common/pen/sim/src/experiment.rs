//! Running a rig experiment in the simulated pen: [`build_rig`] and [`run`] → [`RunResult`].
//! The experiment as data, its presets and its learner are the robot side's
//! (`robot::experiment`, re-exported here so `arena::experiment::RigExperiment` and the
//! rest keep their paths).
pub use robot::experiment::*;

use crate::optimal::optimal_band;
use crate::rig::Rig;

/// Builds the rig of `cfg` for `seed` (not yet run).
pub fn build_rig(cfg: &RigExperiment, seed: u64) -> Result<Rig, ExperimentError> {
    let agent = build_agent(cfg, seed)?;
    let trials = build_plan(cfg, seed);
    let mut rig = Rig::new(cfg.sim.clone(), protocol_of(cfg), agent, trials, seed)?;
    rig.capture_trials(&cfg.capture);
    Ok(rig)
}

/// Runs the experiment `cfg` with `seed`: calibration, then every trial.
pub fn run(cfg: &RigExperiment, seed: u64) -> Result<RunResult, ExperimentError> {
    let mut rig = build_rig(cfg, seed)?;
    let trials = rig.run_trials(cfg.trials)?;
    Ok(RunResult {
        seed,
        system: cfg.system,
        task: cfg.task,
        trials,
        trajectories: rig.trajectories().to_vec(),
        sim_time_s: rig.sim_time_s(),
        calibration: rig.learner().calibration().copied(),
        stats: rig.learner().agent().stats(),
        optimal_band_s: {
            let (lo, hi) = optimal_band(&cfg.sim);
            [lo, hi]
        },
        action_ends: rig.learner().action_ends().to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_system_parameters_stop_a_run_before_it_starts() {
        let mut cfg = preset("qlearn-grid-3-one").unwrap();
        cfg.qlearn.k = 1;
        assert!(matches!(run(&cfg, 1), Err(ExperimentError::Config { system: "qlearn", .. })));
        let mut cfg = preset("xtcs-one").unwrap();
        cfg.xtcs.beta = 0.0;
        assert!(matches!(run(&cfg, 1), Err(ExperimentError::Config { system: "xtcs", .. })));
    }

    #[test]
    fn validate_refuses_what_building_the_rig_refuses_with_the_same_words() {
        let mut cases = Vec::new();
        let mut c = preset("xtcs-two").unwrap();
        c.sim.sensors.period_ns = 15_000_000;
        cases.push(c);
        let mut c = preset("xtcs-two").unwrap();
        c.sim.sensors.period_ns = c.sim.motor.watchdog_ns + c.sim.physics.dt_ns;
        cases.push(c);
        let mut c = preset("tcs-one").unwrap();
        c.sim.physics.wheel_base_m = -1.0;
        cases.push(c);
        let mut c = preset("tcs-one").unwrap();
        c.protocol.timeout_s = -1.0;
        cases.push(c);
        let mut c = preset("xtcs-one").unwrap();
        c.xtcs.beta = 2.0;
        cases.push(c);
        for c in &cases {
            let built = build_rig(c, 0).err().map(|e| e.to_string());
            assert!(built.is_some(), "{c:?} builds");
            assert_eq!(c.validate().err().map(|e| e.to_string()), built);
        }
        preset("xtcs-two").unwrap().validate().unwrap();
    }
}
