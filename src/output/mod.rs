//! What a run leaves behind: the run directory (written to a temporary name,
//! then renamed) and the ParaView (VTK) files. May use the step and below.

pub mod csv_text;
pub mod kernel;
pub mod rates;
pub mod run_dir;
pub mod vtk;
