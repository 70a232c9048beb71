//! jamflow-geom: signed-distance / CSG description of solids and the cut-cell data derived from it.
//!
//! * [`Solid`] — a serde-deserialisable CSG tree (box, cylinder, half-space, union, intersection,
//!   difference, complement, and the paper's orifice-pipe helper). Convention: the signed distance
//!   is **negative inside the solid** and positive in the fluid; [`Solid::distance`] and
//!   [`Solid::normal`] (pointing out of the solid, into the fluid) are what the DEM walls use.
//! * [`CutCells`] — fluid volume fraction per cell and open-area fraction per face of a Cartesian
//!   grid, computed by sub-cell sampling of the signed distance (see `docs/fluid.md`).

mod cutcell;
pub mod lining;
pub mod silo;
mod solid;

pub use cutcell::{CutCells, CutGrid};
pub use solid::{GeomError, OrificePipe, PipeShape, Solid};
