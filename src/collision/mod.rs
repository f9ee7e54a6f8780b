//! Finding and resolving collisions: the cell list, the pair search and the
//! swept-sphere test of trajectory detection and its refinement on the
//! curved paths (`curved_contact`), the contact queue in time
//! order, the cells of stochastic detection, and the collision physics of a
//! contact (friction collision, critical velocity, merge) as pure functions.
//! May use `physics`, `fluid` and the crate's foundations.

pub mod cells;
pub mod contact_queue;
pub mod curved_contact;
pub mod detection;
pub mod encounters;
pub mod neighbour_list;
pub mod outcome;
pub mod pair_search;
pub mod shell_pairs;
pub mod stochastic_cells;
