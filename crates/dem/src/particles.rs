//! Particle storage (structure of arrays), the three particle states of SPEC §1 and the parked
//! state of a queued periodic re-entry (SPEC §4 [D] option).

use jamflow_core::vec3::V3;
use serde::{Deserialize, Serialize};

/// SPEC §1 particle states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    /// Integrated by velocity Verlet, feels contacts, fluid and gravity.
    Moving,
    /// Wall lining: never moves, infinite mass in contacts, invisible to the fluid.
    Fixed,
    /// Never moves, infinite mass in contacts, but counted in φ_s and receives drag (reported).
    Held,
    /// A moving particle that crossed a queued re-entry face (`DemParams::queued_reentry`) and
    /// waits for room at the opposite face: not integrated (zero velocity while parked), no
    /// contacts, invisible to the fluid; its exit velocity is kept in `DemState::parked`.
    Parked,
}

impl State {
    pub fn is_moving(self) -> bool {
        self == State::Moving
    }
    /// Moving now or parked at a queued re-entry (it will move again).
    pub fn is_mobile(self) -> bool {
        matches!(self, State::Moving | State::Parked)
    }
}

/// All particles, moving and immobile, in one structure of arrays.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Global id (stable across reordering, used in output and diagnostics).
    pub id: Vec<u64>,
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    pub omega: Vec<V3>,
    /// Total force of the last force evaluation (contacts + walls + external + gravity).
    pub f: Vec<V3>,
    pub torque: Vec<V3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub state: Vec<State>,
    /// Per-particle external force slot (N), added every step; filled by the fluid coupling.
    pub f_ext: Vec<V3>,
    /// Periodic image counters (number of wraps through each periodic axis, signed).
    pub image: Vec<[i32; 3]>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Sphere mass from density, computed as LAMMPS does (4π/3 · r³ · ρ).
    pub fn sphere_mass(radius: f64, density: f64) -> f64 {
        4.0 * std::f64::consts::PI / 3.0 * radius * radius * radius * density
    }

    /// Append a particle; returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        id: u64,
        x: V3,
        v: V3,
        omega: V3,
        radius: f64,
        density: f64,
        state: State,
    ) -> usize {
        self.id.push(id);
        self.x.push(x);
        self.v.push(v);
        self.omega.push(omega);
        self.f.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.radius.push(radius);
        self.mass.push(Self::sphere_mass(radius, density));
        self.state.push(state);
        self.f_ext.push([0.0; 3]);
        self.image.push([0; 3]);
        self.len() - 1
    }

    /// Reorder all arrays by `perm` (new index → old index).
    pub fn permute(&mut self, perm: &[u32]) {
        fn p<T: Copy>(v: &mut Vec<T>, perm: &[u32]) {
            let old = std::mem::take(v);
            *v = perm.iter().map(|&o| old[o as usize]).collect();
        }
        p(&mut self.id, perm);
        p(&mut self.x, perm);
        p(&mut self.v, perm);
        p(&mut self.omega, perm);
        p(&mut self.f, perm);
        p(&mut self.torque, perm);
        p(&mut self.radius, perm);
        p(&mut self.mass, perm);
        p(&mut self.state, perm);
        p(&mut self.f_ext, perm);
        p(&mut self.image, perm);
    }

    /// Number of moving particles, those parked at a queued re-entry included.
    pub fn n_moving(&self) -> usize {
        self.state.iter().filter(|s| s.is_mobile()).count()
    }
}
