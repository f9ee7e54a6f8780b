//! sootpath: particle-by-particle collision, agglomeration and growth of
//! soot-like micro-particles in a periodic box of turbulent gas.
//! The physics follows `MODEL.md` (shared spec); each module cites its section.

pub mod openfoam;
