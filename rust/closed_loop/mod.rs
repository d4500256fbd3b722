//! The closed loop in flight: a shrinking-horizon replanner whose every tick runs in the core (the momentum
//! estimated from the measurement, the rest of the flight replanned by a warm-started polish, the servos'
//! command led by their lag), so that a loop of 500 Hz to 1 kHz spends its tick planning, not building
//! objects around the plan.
//!
//! - [`segment`]: a plan in force from the flight time it began, evaluated exactly from its cubic pieces;
//! - [`lag`]: the servos' first-order lag, fitted from the ticks;
//! - [`replanner`]: the ticks themselves;
//! - [`tree_segment`], [`tree_replanner`]: the same for a planar tree of k joints.

pub mod lag;
pub mod replanner;
pub mod segment;
pub mod tree_replanner;
pub mod tree_segment;
