//! Six T200 thrusters: allocation matrix, asymmetric limits, first-order lag, and the allocator
//! from a commanded body wrench to thrusts.
//!
//! The body wrench of thrusts `t` is `τ = B t` with the 6×6 allocation matrix `B` of the standard
//! BlueROV2 frame (FRD, rows `X, Y, Z, K, M, N`, columns `T0..T5`). Each thrust lies in
//! `[−39.9, 51.5]` N (16 V) and follows its command with a first-order lag
//! `T ṫ = t_cmd − t`, integrated exactly: `t+ = t_cmd + (t − t_cmd) e^{−h/T}`.
//!
//! ## Allocation
//!
//! [`Allocator`] maps a commanded wrench of the chosen DOF ([`AllocationMode::Dof4`]:
//! `X, Y, Z, N`, the controllers' four; [`AllocationMode::Dof5`]: those and a zero roll moment,
//! the closed loop's default; [`AllocationMode::Dof6`]: all six) to thrusts:
//!
//! 1. `t* = B_c⁺ τ_c`, the minimum-norm thrusts that produce the commanded rows exactly
//!    (`B_c`: the commanded rows of `B`, pseudo-inverse computed once). If `t*` is within the
//!    limits it is the answer: the wrench is reproduced exactly.
//! 2. Otherwise, `t = t₀ + α t*` with the largest `α ∈ [0, 1]` that keeps every thrust within its
//!    limits, where `t₀ = (I − B_c⁺ B_c) c` is the centre `c` of the thrust box projected on the
//!    null space of `B_c` (it produces no commanded wrench, and uses the larger forward range of
//!    the asymmetric limits; `t₀ = 0` if it is not inside the box, or in `Dof6` where the null
//!    space is empty). The produced wrench of the commanded rows is then exactly `α τ_c`:
//!    saturation scales the wrench down and **keeps its direction**; `α` and a saturation flag
//!    are reported. (This is conservative — a box-constrained least squares could give a larger
//!    wrench in a different direction — but it never turns a command.)
//!
//! In `Dof4`, roll and pitch are not commanded: they get what the thrusters produce as a side
//! effect (the plant's restoring moments handle them); a sway force then rolls the vehicle by
//! `−0.0726 m × Y`, which `Dof5` cancels with the vertical thrusters. Note that the standard frame's `B` has
//! rank 5: its pitch row is `M = 0.07255 X − 0.0025 Z` (the horizontal thrusters sit 7.3 cm
//! below the body origin), so pitch is not controllable; in `Dof6` the allocator reproduces the
//! least-squares projection of the commanded wrench onto the range of `B` (exact for wrenches in
//! that range), and a surge force always comes with a pitch moment of 0.0726 m × X.

use nalgebra::{SMatrix, SVector};

use super::{check_finite, SimError, N_THRUSTERS};

/// The allocation matrix of the standard BlueROV2 (FRD; rows `X, Y, Z, K, M, N`; columns
/// `T0..T5`), with the four digits of its published table (0.7071, not `FRAC_1_SQRT_2`).
#[allow(clippy::approx_constant)]
pub const BLUEROV2_ALLOCATION: [[f64; 6]; 6] = [
    [0.7071, 0.7071, -0.7071, -0.7071, 0.0, 0.0],
    [-0.7071, 0.7071, -0.7071, 0.7071, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, -1.0, -1.0],
    [0.0513, -0.0513, 0.0513, -0.0513, -0.1105, 0.1105],
    [0.0513, 0.0513, -0.0513, -0.0513, 0.0025, 0.0025],
    [-0.1665, 0.1665, 0.1750, -0.1750, 0.0, 0.0],
];

/// Thruster geometry, limits and dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrusterConfig {
    /// Allocation matrix `B` (rows `X, Y, Z, K, M, N`; columns thrusters).
    pub allocation: SMatrix<f64, 6, N_THRUSTERS>,
    /// Largest forward thrust of each thruster (N, positive).
    pub max_forward: f64,
    /// Largest reverse thrust of each thruster (N, positive: the thrust is ≥ −max_reverse).
    pub max_reverse: f64,
    /// Time constant of the first-order lag (s); 0 for none.
    pub time_constant: f64,
}

impl ThrusterConfig {
    /// The standard BlueROV2: [`BLUEROV2_ALLOCATION`], +51.5 N / −39.9 N (T200 at 16 V), 0.2 s lag.
    pub fn bluerov2() -> Self {
        Self {
            allocation: SMatrix::from_fn(|i, j| BLUEROV2_ALLOCATION[i][j]),
            max_forward: 51.5,
            max_reverse: 39.9,
            time_constant: 0.2,
        }
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_finite("thruster allocation", self.allocation.as_slice())?;
        if !(self.max_forward.is_finite() && self.max_forward > 0.0) {
            return Err(SimError::Config("max_forward must be positive".into()));
        }
        if !(self.max_reverse.is_finite() && self.max_reverse > 0.0) {
            return Err(SimError::Config("max_reverse must be positive".into()));
        }
        if !(self.time_constant.is_finite() && self.time_constant >= 0.0) {
            return Err(SimError::Config("time_constant must be >= 0".into()));
        }
        Ok(())
    }

    /// Clamps a thrust into `[−max_reverse, max_forward]`.
    pub fn clamp(&self, t: f64) -> f64 {
        t.clamp(-self.max_reverse, self.max_forward)
    }

    /// The body wrench `B t` of thrusts `t`.
    pub fn wrench(&self, t: &[f64; N_THRUSTERS]) -> [f64; 6] {
        let w = self.allocation * SVector::<f64, N_THRUSTERS>::from_column_slice(t);
        core::array::from_fn(|i| w[i])
    }
}

impl Default for ThrusterConfig {
    fn default() -> Self {
        Self::bluerov2()
    }
}

/// The thrusters' state: the actual thrusts, lagging behind their commands.
#[derive(Debug, Clone, PartialEq)]
pub struct Thrusters {
    config: ThrusterConfig,
    thrust: [f64; N_THRUSTERS],
    failed: [bool; N_THRUSTERS],
}

impl Thrusters {
    /// Thrusters at rest (zero thrust).
    pub fn new(config: ThrusterConfig) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self {
            config,
            thrust: [0.0; N_THRUSTERS],
            failed: [false; N_THRUSTERS],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ThrusterConfig {
        &self.config
    }

    /// The actual thrusts (N).
    pub fn thrust(&self) -> &[f64; N_THRUSTERS] {
        &self.thrust
    }

    /// Sets the actual thrusts (clamped to the limits).
    pub fn set_thrust(&mut self, t: &[f64; N_THRUSTERS]) {
        self.thrust = core::array::from_fn(|i| self.config.clamp(t[i]));
    }

    /// The body wrench of the actual thrusts.
    pub fn wrench(&self) -> [f64; 6] {
        self.config.wrench(&self.thrust)
    }

    /// Thruster `i` fails: its thrust is zero from now on, whatever it is commanded (a fouled
    /// propeller, a dead ESC). An index out of range is ignored.
    pub fn fail(&mut self, i: usize) {
        if i < N_THRUSTERS {
            self.failed[i] = true;
            self.thrust[i] = 0.0;
        }
    }

    /// Which thrusters have failed.
    pub fn failed(&self) -> &[bool; N_THRUSTERS] {
        &self.failed
    }

    /// Advances the lag by `h` seconds with the command `cmd` held (exact discretisation; the
    /// command is clamped to the limits first, and non-finite commands count as zero).
    pub fn step(&mut self, cmd: &[f64; N_THRUSTERS], h: f64) {
        let decay = if self.config.time_constant > 0.0 {
            (-h / self.config.time_constant).exp()
        } else {
            0.0
        };
        for ((t, &c), &failed) in self.thrust.iter_mut().zip(cmd).zip(&self.failed) {
            let c = if failed {
                0.0
            } else if c.is_finite() {
                self.config.clamp(c)
            } else {
                0.0
            };
            *t = c + (*t - c) * decay;
        }
    }
}

/// Which DOF of the wrench the allocator reproduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AllocationMode {
    /// Surge, sway, heave and yaw (`X, Y, Z, N`); roll and pitch are left free.
    #[default]
    Dof4,
    /// Surge, sway, heave, roll and yaw (`X, Y, Z, K, N`): roll is held by the vertical
    /// thrusters, pitch is left free. On the standard frame the pitch moment is not independent
    /// (`M = 0.07255 X − 0.0025 Z`), so this is the most the frame can reproduce.
    Dof5,
    /// All six DOF.
    Dof6,
}

impl AllocationMode {
    /// The rows of `B` (indices into `X, Y, Z, K, M, N`) that are commanded.
    pub fn rows(self) -> &'static [usize] {
        match self {
            AllocationMode::Dof4 => &[0, 1, 2, 5],
            AllocationMode::Dof5 => &[0, 1, 2, 3, 5],
            AllocationMode::Dof6 => &[0, 1, 2, 3, 4, 5],
        }
    }
}

/// The result of one allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Thrust commands, within the limits (N).
    pub thrust: [f64; N_THRUSTERS],
    /// The body wrench `B t` these thrusts produce (all six rows).
    pub wrench: [f64; 6],
    /// The factor `α ∈ [0, 1]` the commanded rows were scaled by (1: reproduced exactly).
    pub scale: f64,
    /// Whether the command exceeded the limits (`scale < 1`).
    pub saturated: bool,
}

/// Body wrench → thrusts within the limits (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Allocator {
    config: ThrusterConfig,
    mode: AllocationMode,
    /// `B_c⁺` embedded in a 6×6 matrix (zero columns for the rows that are not commanded).
    pinv: SMatrix<f64, N_THRUSTERS, 6>,
    /// `t₀`: the box centre projected on the null space of `B_c` (or zero).
    base: [f64; N_THRUSTERS],
}

impl Allocator {
    /// An allocator for the thrusters `config` reproducing the DOF of `mode`.
    ///
    /// In `Dof4`, fails if the rows `X, Y, Z, N` of `B` do not have full rank. In `Dof6` a
    /// rank-deficient `B` is accepted and `B⁺` gives the least-squares wrench.
    pub fn new(config: ThrusterConfig, mode: AllocationMode) -> Result<Self, SimError> {
        config.validate()?;
        let b = &config.allocation;
        let (pinv, rank) = match mode {
            AllocationMode::Dof4 => rows_pseudo_inverse(b, mode.rows())?,
            AllocationMode::Dof5 => rows_pseudo_inverse(b, mode.rows())?,
            AllocationMode::Dof6 => {
                let svd = b.svd(true, true);
                let rank = svd.rank(1e-9);
                let p = svd
                    .pseudo_inverse(1e-9)
                    .map_err(|e| SimError::Config(format!("allocation pseudo-inverse: {e}")))?;
                (p, rank)
            }
        };
        // Dof4 and Dof5 need full row rank; in Dof6 a rank-deficient `B` (the standard frame:
        // rank 5) gives the least-squares wrench.
        let rows = mode.rows().len();
        if mode != AllocationMode::Dof6 && rank < rows {
            return Err(SimError::Config(format!(
                "the commanded rows of the allocation matrix have rank {rank} < {rows}"
            )));
        }
        // Null-space projector I − B_c⁺ B_c (B_c⁺ B_c = pinv · B because the unused columns of
        // pinv are zero).
        let proj = SMatrix::<f64, N_THRUSTERS, N_THRUSTERS>::identity() - pinv * b;
        let centre = 0.5 * (config.max_forward - config.max_reverse);
        let t0 = proj * SVector::<f64, N_THRUSTERS>::repeat(centre);
        let inside = t0
            .iter()
            .all(|&t| t > -config.max_reverse && t < config.max_forward);
        let base = if inside {
            core::array::from_fn(|i| if t0[i].abs() < 1e-12 { 0.0 } else { t0[i] })
        } else {
            [0.0; N_THRUSTERS]
        };
        Ok(Self {
            config,
            mode,
            pinv,
            base,
        })
    }

    /// An allocator that knows thruster `failed` is dead: it allocates over the others (the
    /// column of `failed` zeroed, its command always zero). Fails if the others cannot
    /// reproduce the DOF of `mode` (on the standard frame in `Dof5`: a vertical thruster; a
    /// horizontal one leaves three for `X, Y, N`).
    pub fn without_thruster(
        config: ThrusterConfig,
        mode: AllocationMode,
        failed: usize,
    ) -> Result<Self, SimError> {
        if failed >= N_THRUSTERS {
            return Err(SimError::Config(format!("no thruster T{failed}")));
        }
        let mut reduced = config;
        reduced.allocation.column_mut(failed).fill(0.0);
        let mut a = Self::new(reduced, mode)?;
        // Exactly zero, not the pseudo-inverse's rounding of it.
        a.pinv.row_mut(failed).fill(0.0);
        a.base[failed] = 0.0;
        Ok(a)
    }

    /// The standard BlueROV2 in `Dof4` mode.
    pub fn bluerov2() -> Self {
        // The standard configuration is valid and has full rank.
        match Self::new(ThrusterConfig::bluerov2(), AllocationMode::Dof4) {
            Ok(a) => a,
            Err(e) => unreachable!("the BlueROV2 allocation is valid: {e}"),
        }
    }

    /// The allocation mode.
    pub fn mode(&self) -> AllocationMode {
        self.mode
    }

    /// The thruster configuration.
    pub fn config(&self) -> &ThrusterConfig {
        &self.config
    }

    /// Thrusts for the wrench `tau = [X, Y, Z, K, M, N]` (in `Dof4`, `K` and `M` are ignored, in
    /// `Dof5` `M`).
    pub fn allocate(&self, tau: &[f64; 6]) -> Result<Allocation, SimError> {
        check_finite("commanded wrench", tau)?;
        let ts = self.pinv * SVector::<f64, 6>::from_column_slice(tau);
        let (lo, hi) = (-self.config.max_reverse, self.config.max_forward);
        let exact = ts.iter().all(|&t| t >= lo && t <= hi);
        let (thrust, scale) = if exact {
            (core::array::from_fn(|i| ts[i]), 1.0)
        } else {
            let mut alpha: f64 = 1.0;
            for (i, &t) in ts.iter().enumerate() {
                let b = self.base[i];
                if t > 0.0 {
                    alpha = alpha.min((hi - b) / t);
                } else if t < 0.0 {
                    alpha = alpha.min((lo - b) / t);
                }
            }
            let alpha = alpha.clamp(0.0, 1.0);
            let thrust: [f64; N_THRUSTERS] =
                core::array::from_fn(|i| (self.base[i] + alpha * ts[i]).clamp(lo, hi));
            (thrust, alpha)
        };
        Ok(Allocation {
            thrust,
            wrench: self.config.wrench(&thrust),
            scale,
            saturated: scale < 1.0,
        })
    }

    /// The linear map from the four-DOF wrench `[X, Y, Z, N]` to the minimum-norm thrusts
    /// `t* = B_c⁺ τ_c` of step 1 (roll and pitch moments zero where commanded): the thrusts the
    /// allocator gives whenever they are within the limits.
    pub fn thrust_map4(&self) -> SMatrix<f64, N_THRUSTERS, 4> {
        SMatrix::from_fn(|i, j| self.pinv[(i, [0, 1, 2, 5][j])])
    }

    /// Thrusts for the four-DOF wrench `[X, Y, Z, N]` (roll moment zero in `Dof5` and `Dof6`,
    /// pitch moment zero in `Dof6`).
    pub fn allocate4(&self, tau: &[f64; 4]) -> Result<Allocation, SimError> {
        self.allocate(&[tau[0], tau[1], tau[2], 0.0, 0.0, tau[3]])
    }
}

/// `B_c⁺` of the commanded rows of `b`, embedded in a 6×6 matrix (zero columns for the rows
/// that are not commanded), and the rank of `B_c`. Runs once, at construction.
fn rows_pseudo_inverse(
    b: &SMatrix<f64, 6, N_THRUSTERS>,
    rows: &[usize],
) -> Result<(SMatrix<f64, N_THRUSTERS, 6>, usize), SimError> {
    let bc = nalgebra::DMatrix::<f64>::from_fn(rows.len(), N_THRUSTERS, |i, j| b[(rows[i], j)]);
    let svd = bc.svd(true, true);
    let rank = svd.rank(1e-9);
    let p = svd
        .pseudo_inverse(1e-9)
        .map_err(|e| SimError::Config(format!("allocation pseudo-inverse: {e}")))?;
    let mut full = SMatrix::<f64, N_THRUSTERS, 6>::zeros();
    for (k, &r) in rows.iter().enumerate() {
        for i in 0..N_THRUSTERS {
            full[(i, r)] = p[(i, k)];
        }
    }
    Ok((full, rank))
}
