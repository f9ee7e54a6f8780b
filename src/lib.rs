//! sootpath: particle-by-particle collision, agglomeration and growth of
//! soot-like micro-particles in a periodic box of turbulent gas.
//! The physics follows `MODEL.md` (shared spec); each module cites its section.

pub mod config;
pub mod drag;
pub mod gas;
pub mod openfoam;
pub mod outcome;
pub mod periodic;
pub mod rng;
pub mod turbulence;
