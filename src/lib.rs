//! sootpath: particle-by-particle collision, agglomeration and growth of
//! soot-like micro-particles in a periodic box of turbulent gas.
//! The physics follows `MODEL.md` (shared spec); each module cites its section.

pub mod cells;
pub mod config;
pub mod detection;
pub mod drag;
pub mod gas;
pub mod kinetic;
pub mod lineage;
pub mod motion;
pub mod openfoam;
pub mod outcome;
pub mod output;
pub mod particles;
pub mod periodic;
pub mod plot;
pub mod rng;
pub mod run;
pub mod simulation;
pub mod story;
pub mod sweep;
pub mod turbulence;
pub mod vtk;
