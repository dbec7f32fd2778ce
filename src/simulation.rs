//! A scene built and stepped: the one code path shared by the CLI runner and the FMU.
//!
//! NOTE: the stepping internals are being filled in by the engine/face/jaw work; the public API
//! below is the contract the FMU and the CLI rely on.

use crate::config::SimulationConfig;
use crate::metrics::LipMetrics;
use crate::scene::{JawMuscle, OoSet};
use std::fmt;

/// Why a simulation could not be built.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The offending parameter, named as in the FMU (e.g. `material.c10`, `anatomy.overjet`).
    pub parameter: String,
    /// What is wrong with it.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid parameter {}: {}", self.parameter, self.message)
    }
}
impl std::error::Error for ConfigError {}

/// Why an `advance` could not be completed. The simulation is left at its state before the call.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFailure {
    /// Human-readable reason (Newton failure, inverted element, non-finite value…).
    pub reason: String,
    /// Time of the last successfully completed internal step (s) before the rollback.
    pub last_good_time: f64,
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "step failed: {}", self.reason)
    }
}
impl std::error::Error for StepFailure {}

/// Statistics of the last `advance` call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Internal steps taken (including sub-steps).
    pub internal_steps: usize,
    /// Rejected steps that were halved.
    pub substeps: usize,
    /// Newton iterations (linear solves) in total.
    pub newton_iterations: usize,
    /// Largest |J − 1| over all elements at the end of the call.
    pub max_volume_change: f64,
    /// Largest contact penetration at the end of the call (mm).
    pub max_penetration_mm: f64,
}

/// Cumulative wall time per stage (s) and call counts, readable by the caller.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageCounters {
    /// Element and global assembly.
    pub assemble_s: f64,
    /// Numeric factorisation.
    pub factorize_s: f64,
    /// Triangular solves.
    pub solve_s: f64,
    /// Contact detection and contributions.
    pub contact_s: f64,
    /// Lip metrics.
    pub metrics_s: f64,
    /// Number of numeric factorisations.
    pub factorizations: usize,
    /// Unknowns in the global system.
    pub dofs: usize,
}

/// A complete, restorable simulation state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimState {
    /// Time (s).
    pub time: f64,
    /// Flat state vector (positions, velocities, rigid coordinates, contact multipliers…).
    pub values: Vec<f64>,
    /// OO activations in [`OoSet::all`] order.
    pub oo_activation: [f64; 24],
    /// Jaw muscle activations in [`JawMuscle::ALL`] order.
    pub jaw_activation: [f64; 9],
}

const STATE_MAGIC: &[u8; 8] = b"LIPJAWS1";

impl SimState {
    /// Serialises to bytes (little-endian f64s behind a magic header and a length).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(8 + 8 + 8 * (1 + 24 + 9 + self.values.len()));
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&(self.values.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.time.to_le_bytes());
        for v in self
            .oo_activation
            .iter()
            .chain(&self.jaw_activation)
            .chain(&self.values)
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Parses what [`SimState::to_bytes`] wrote.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < 24 || &bytes[..8] != STATE_MAGIC {
            return Err("not a LipJaw state (bad header)".into());
        }
        let n = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
        let expected = 16 + 8 * (1 + 24 + 9) + n.checked_mul(8).ok_or("state length overflows")?;
        if bytes.len() != expected {
            return Err(format!(
                "state has {} bytes, expected {expected}",
                bytes.len()
            ));
        }
        let mut it = bytes[16..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()));
        let time = it.next().unwrap();
        let mut oo = [0.0; 24];
        oo.iter_mut().for_each(|v| *v = it.next().unwrap());
        let mut jaw = [0.0; 9];
        jaw.iter_mut().for_each(|v| *v = it.next().unwrap());
        Ok(SimState {
            time,
            values: it.collect(),
            oo_activation: oo,
            jaw_activation: jaw,
        })
    }
}

/// A built scene and its state.
pub struct Simulation {
    config: SimulationConfig,
    time: f64,
    oo_activation: [f64; 24],
    jaw_activation: [f64; 9],
    last_stats: StepStats,
    counters: StageCounters,
}

impl Simulation {
    /// Builds the scene the configuration names (and nothing else).
    pub fn new(config: SimulationConfig) -> Result<Self, ConfigError> {
        config.anatomy.validate().map_err(|e| ConfigError {
            parameter: format!("anatomy.{}", e.parameter),
            message: e.to_string(),
        })?;
        Ok(Self {
            config,
            time: 0.0,
            oo_activation: [0.0; 24],
            jaw_activation: [0.0; 9],
            last_stats: StepStats::default(),
            counters: StageCounters::default(),
        })
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &SimulationConfig {
        &self.config
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets an OO set's activation (clamped to [0, 1] by the caller's policy; stored as given).
    pub fn set_oo_activation(&mut self, set: OoSet, a: f64) {
        self.oo_activation[set.index()] = a;
    }

    /// An OO set's activation.
    pub fn oo_activation(&self, set: OoSet) -> f64 {
        self.oo_activation[set.index()]
    }

    /// Sets a jaw muscle pair's activation (ignored when the scene has no jaw).
    pub fn set_jaw_activation(&mut self, m: JawMuscle, a: f64) {
        self.jaw_activation[m.index()] = a;
    }

    /// A jaw muscle pair's activation.
    pub fn jaw_activation(&self, m: JawMuscle) -> f64 {
        self.jaw_activation[m.index()]
    }

    /// Advances by `dt` seconds with activations held constant, in internal steps no larger than
    /// the solver step, halving rejected steps. On failure the state is rolled back to the call's
    /// start and the reason returned.
    pub fn advance(&mut self, dt: f64) -> Result<StepStats, StepFailure> {
        if dt.is_nan() || dt <= 0.0 || !dt.is_finite() {
            return Err(StepFailure {
                reason: format!("step size {dt} is not positive"),
                last_good_time: self.time,
            });
        }
        // Stub until the engine lands: time only.
        let n = (dt / self.config.solver.step_size).ceil().max(1.0) as usize;
        self.time += dt;
        self.last_stats = StepStats {
            internal_steps: n,
            ..Default::default()
        };
        Ok(self.last_stats)
    }

    /// Lip metrics of the current posture.
    pub fn metrics(&self) -> LipMetrics {
        LipMetrics::default()
    }

    /// Statistics of the last `advance`.
    pub fn last_stats(&self) -> StepStats {
        self.last_stats
    }

    /// Cumulative stage counters.
    pub fn counters(&self) -> StageCounters {
        self.counters
    }

    /// A restorable copy of the state.
    pub fn save_state(&self) -> SimState {
        SimState {
            time: self.time,
            values: vec![],
            oo_activation: self.oo_activation,
            jaw_activation: self.jaw_activation,
        }
    }

    /// Restores a state saved from a simulation with the same configuration.
    pub fn restore_state(&mut self, s: &SimState) -> Result<(), String> {
        self.time = s.time;
        self.oo_activation = s.oo_activation;
        self.jaw_activation = s.jaw_activation;
        Ok(())
    }
}
