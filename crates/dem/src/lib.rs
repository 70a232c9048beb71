//! jamflow-dem: soft-sphere discrete element method with LAMMPS `gran/hooke/history` semantics
//! (SPEC §1): moving, fixed and held spheres, Hooke and Hertz–Mindlin contacts with tangential
//! history and Coulomb cap, flat walls, periodic axes, gravity, an external force slot for the fluid
//! coupling, velocity Verlet with rotation, cell-list neighbour search with a Verlet skin, rayon.

// Axis loops `for a in 0..3` index several arrays at once and read like the equations.
#![allow(clippy::needless_range_loop)]

pub mod checkpoint;
pub mod contact;
pub mod lammps;
pub mod neighbor;
pub mod packing;
pub mod particles;
pub mod timestep;
pub mod validate;
pub mod walls;
pub mod world;

pub use contact::{ContactModel, Damping, HertzMindlin, HookeHistory};
pub use particles::{Particles, State};
pub use walls::PlaneWall;
pub use world::{DemError, DemParams, DemState, DemWorld, Energies, ForceStats, Potential};
