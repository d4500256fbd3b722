//! The closed loop in flight: a shrinking-horizon replanner whose every tick runs in the core (the momentum
//! estimated from the measurement, the rest of the flight replanned by a warm-started polish, the servos'
//! command led by their lag), so that a loop of 500 Hz to 1 kHz spends its tick planning, not building
//! objects around the plan.
//!
//! - [`motion`]: the joints' motion of a plan in force, evaluated exactly from its cubic pieces;
//! - [`horizon`]: the plans in force and the rule that puts a replan in force within its budget;
//! - [`lag`]: the servos' first-order lag, fitted from the ticks;
//! - [`mass_fit`]: a tree's masses, fitted from the ticks to the momentum they conserve;
//! - [`segment`], [`replanner`]: the two-joint robot's plans in force and its ticks;
//! - [`tree_segment`], [`tree_replanner`]: the same for a planar tree of k joints.

pub mod horizon;
pub mod lag;
pub mod mass_fit;
pub mod motion;
pub mod replanner;
pub mod segment;
pub mod tree_replanner;
pub mod tree_segment;
