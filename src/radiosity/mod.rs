//! Classical radiosity (issue 17, in progress): the view-independent
//! solution of B_i = E_i + ρ_i Σ_j F_ij B_j over patches, a cross-check that
//! shares no code with the path tracer or the VPL renderer.
//!
//! So far: form factors by ray casting on the CPU (`form_factor`), checked
//! against analytic values. Meshing, the GPU hemicube, the solvers and the
//! display are still to come.

pub mod form_factor;
