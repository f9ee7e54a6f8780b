//! Pure functions of the state of the gas and of one particle: gas
//! properties, the turbulence estimate of the pipe, drag and Stokes numbers,
//! the kinetic-theory collision rates that a run is compared with, and the
//! confidence intervals of what a run counts; settling and Brownian motion
//! and their coagulation kernels.
//! Uses nothing else of the crate: every other folder may use it.

pub mod brownian;
pub mod drag;
pub mod gas;
pub mod kinetic;
pub mod settling;
pub mod size_classes;
pub mod turbulence;
pub mod uncertainty;
