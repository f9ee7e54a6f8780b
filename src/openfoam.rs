//! Reader for the VTK export of the OpenFOAM pipe case (MODEL.md section 2, source 3).
