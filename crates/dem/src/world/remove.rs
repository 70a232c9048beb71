//! Removing particles from a running world (the silo's discharged beads): the arrays are
//! compacted in their current order, the wall histories follow their particles, and the
//! neighbour list is rebuilt with the pair histories of the kept particles carried over, so the
//! kept particles continue exactly as if the removed ones had gone out of range.

use super::DemWorld;
use crate::contact::ContactModel;

impl<M: ContactModel> DemWorld<M> {
    /// Remove the particles with `remove[i]` (call between steps); returns how many were
    /// removed. The forces of the last evaluation stay with the kept particles (their next half
    /// kick uses them, as it would without the removal).
    pub fn remove_particles(&mut self, remove: &[bool]) -> usize {
        let n = self.state.p.len();
        assert_eq!(remove.len(), n, "one flag per particle");
        let keep: Vec<u32> = (0..n as u32).filter(|&i| !remove[i as usize]).collect();
        let removed = n - keep.len();
        if removed == 0 {
            return 0;
        }
        self.permute_particles(&keep);
        if self.state.setup_done {
            self.rebuild_mapped(Some(keep));
        } else {
            // not built yet: the first step's set-up builds the list
            self.state.nl = Default::default();
            self.state.x_ref.clear();
        }
        removed
    }
}

#[cfg(test)]
mod tests {
    use crate::contact::{Damping, HookeHistory};
    use crate::neighbor::BoxDims;
    use crate::{DemParams, DemWorld, Particles, State};

    fn world(extra: bool) -> DemWorld<HookeHistory> {
        let mut p = Particles::default();
        let d = 1e-3;
        // a small resting stack under gravity on a fixed floor row, plus (optionally) a
        // far-away falling particle that is removed
        for k in 0..5 {
            p.push(
                k + 1,
                [k as f64 * d, 0.0, 0.5 * d],
                [0.0; 3],
                [0.0; 3],
                0.5 * d,
                2200.0,
                State::Fixed,
            );
        }
        for k in 0..4 {
            p.push(
                10 + k,
                [(k as f64 + 0.5) * d, 0.0, 1.35 * d],
                [0.01, 0.0, 0.0],
                [0.0; 3],
                0.5 * d,
                2200.0,
                State::Moving,
            );
        }
        if extra {
            p.push(
                99,
                [2.0 * d, 0.0, 8.0 * d],
                [0.0; 3],
                [0.0; 3],
                0.5 * d,
                2200.0,
                State::Moving,
            );
        }
        let params = DemParams {
            dt: 1e-6,
            skin: 1e-4,
            gravity: [0.0, 0.0, -9.81],
            bx: BoxDims {
                lo: [-5e-3, -5e-3, -5e-3],
                hi: [10e-3, 5e-3, 10e-3],
                periodic: [false; 3],
            },
            walls: Vec::new(),
            no_immobile_wrap: [false; 3],
            sort_every: 0,
            max_overlap_fraction: 0.1,
            escape_margin: 0.0,
            reflect_lo: [false; 3],
            queued_reentry: [false; 3],
        };
        DemWorld::new(
            params,
            HookeHistory::new(5000.0, 1428.0, 99200.0, 49600.0, 0.4, Damping::Gamma),
            p,
            1,
        )
    }

    #[test]
    fn removing_an_out_of_range_particle_leaves_the_others_bit_identical() {
        let mut a = world(false);
        let mut b = world(true);
        a.run(300).unwrap();
        b.run(300).unwrap();
        let flags: Vec<bool> = b.state.p.id.iter().map(|&i| i == 99).collect();
        assert_eq!(b.remove_particles(&flags), 1);
        assert_eq!(b.state.p.len(), a.state.p.len());
        a.run(2000).unwrap();
        b.run(2000).unwrap();
        assert_eq!(a.state.p.id, b.state.p.id);
        assert_eq!(a.state.p.x, b.state.p.x);
        assert_eq!(a.state.p.v, b.state.p.v);
        assert_eq!(a.state.nl.shear, b.state.nl.shear);
    }
}
