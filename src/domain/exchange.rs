//! Migration and halo exchange over slabs (on one axis or two, `grid.rs`).
//!
//! Records are flat `f64` runs (ids and small integers travel as exact bit
//! patterns), so one message per partner moves a whole exchange. The
//! partners are the ranks whose boxes, widened by the halo width, overlap
//! this rank's box (`SlabGrid::partners`): a halo exchange or a migration between rebuilds
//! talks only to them, point to point (`ExchangeMode::Partners`, the
//! default). A migration after the faces moved may need any rank: it then
//! takes the all-to-all-v over every rank, which `ExchangeMode::AllToAll`
//! uses for everything. Ghosts are appended in source-rank order either
//! way; the physics does not care, because the neighbour order is canonical
//! (`neighbors.rs`).
//!
//! The halo plan (which owned particle goes to which rank) is made when the
//! neighbour list is rebuilt and reused until the next rebuild: every later
//! exchange of the step (positions, then the fields each pass declares) sends the same
//! particles in the same order, so the receiver knows where each value goes.

use super::grid::SlabGrid;
use super::slabs::Slabs;
use super::Domain;
use crate::particles::{Field, Kind, Particles};
use nalgebra::SVector;

/// How exchanges travel (`decomposition.exchange`): both give the same
/// bits, so the choice is speed only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExchangeMode {
    /// Point-to-point with the halo partners; an all-to-all only for a
    /// migration that needs a rank beyond them.
    #[default]
    Partners,
    /// One all-to-all-v over every rank for every exchange.
    AllToAll,
}

impl ExchangeMode {
    /// The scene's name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            ExchangeMode::Partners => "partners",
            ExchangeMode::AllToAll => "all_to_all",
        }
    }
}

/// The slabs and the current halo plan of this rank.
#[derive(Clone, Debug)]
pub struct Decomposition {
    pub grid: SlabGrid,
    /// Ghost width: the largest cutoff plus the neighbour-list skin.
    pub halo_width: f64,
    pub mode: ExchangeMode,
    /// The halo partners of the plan (`SlabGrid::partners`), ascending.
    partners: Vec<usize>,
    /// Migrations that went to the partners only, and those that took the
    /// all-to-all (a rank beyond the partners, or `AllToAll`).
    pub migrations_to_partners: u64,
    pub migrations_to_all: u64,
    /// Owned indices sent to each rank as ghosts (empty for this rank).
    send: Vec<Vec<u32>>,
    /// Ghosts received from each rank, in rank order.
    recv_counts: Vec<usize>,
}

/// A kind travels as its code (`Kind::code`, the table snapshots and
/// checkpoints use too).
fn kind_code(k: Kind) -> f64 {
    f64::from(k.code())
}

/// The kind of a record this code packed: a code outside the table would be
/// a bug in the packing, never input.
fn kind_of(code: f64) -> Kind {
    Kind::from_code(code as u8).expect("exchange records carry a kind code from Kind::code")
}

/// Length of an owned particle's migration record.
const fn owned_record<const D: usize>() -> usize {
    6 + 3 * D
}

/// Length of a ghost record made at a rebuild.
const fn ghost_record<const D: usize>() -> usize {
    3 + 2 * D
}

fn push_vector<const D: usize>(out: &mut Vec<f64>, v: &SVector<f64, D>) {
    out.extend_from_slice(v.as_slice());
}

fn read_vector<const D: usize>(rec: &[f64]) -> SVector<f64, D> {
    SVector::<f64, D>::from_column_slice(&rec[..D])
}

/// Everything an owned particle carries to its new rank: the evolving state
/// and the last acceleration and du/dt (the next kick needs them).
pub fn pack_owned<const D: usize>(p: &Particles<D>, i: usize, out: &mut Vec<f64>) {
    out.push(f64::from_bits(p.id[i]));
    out.push(kind_code(p.kind[i]));
    out.push(p.origin[i] as f64);
    out.push(p.mass[i]);
    push_vector(out, &p.position[i]);
    push_vector(out, &p.velocity[i]);
    out.push(p.internal_energy[i]);
    push_vector(out, &p.acceleration[i]);
    out.push(p.energy_rate[i]);
}

/// Append a migrated particle as owned (ghosts must have been dropped).
pub fn unpack_owned<const D: usize>(rec: &[f64], p: &mut Particles<D>) {
    let x = 4;
    let v = x + D;
    let u = v + D;
    let a = u + 1;
    p.push(
        rec[0].to_bits(),
        kind_of(rec[1]),
        rec[2] as i32,
        rec[3],
        read_vector(&rec[x..]),
        read_vector(&rec[v..]),
        rec[u],
    );
    let i = p.n_owned - 1;
    p.acceleration[i] = read_vector(&rec[a..]);
    p.energy_rate[i] = rec[a + D];
}

/// The halo plan of rank `me`: for every rank, the owned particles (indices
/// into `coordinates`, the positions along the split axis) it needs as
/// ghosts, in index order. Pure, so it is tested without MPI.
pub fn halo_plan(slabs: &Slabs, me: usize, width: f64, coordinates: &[f64]) -> Vec<Vec<u32>> {
    plan_by(slabs.ranks(), me, coordinates, |&x| slabs.ranks_within(x, width))
}

/// The halo plan of rank `me` for any decomposition of `ranks` ranks:
/// particle i goes to every rank of `ranks_within(point i)` but `me`, in
/// index order (the solver's `SlabGrid`, and the model's decompositions).
pub fn plan_by<P, I: IntoIterator<Item = usize>>(
    ranks: usize,
    me: usize,
    points: &[P],
    ranks_within: impl Fn(&P) -> I,
) -> Vec<Vec<u32>> {
    let mut send = vec![Vec::new(); ranks];
    for_each_send(me, points, ranks_within, |r, i| send[r].push(i));
    send
}

/// The sends of `plan_by` one at a time, `send(rank, i)`, by point index,
/// then in the order of `ranks_within`: for a caller that keeps only the
/// ranks that receive something (the scaling model at thousands of ranks,
/// where one list per rank per sender is a count of ranks squared).
pub fn for_each_send<P, I: IntoIterator<Item = usize>>(
    me: usize,
    points: &[P],
    ranks_within: impl Fn(&P) -> I,
    mut send: impl FnMut(usize, u32),
) {
    for (i, p) in points.iter().enumerate() {
        for r in ranks_within(p) {
            if r != me {
                send(r, i as u32);
            }
        }
    }
}

impl Decomposition {
    pub fn new(grid: SlabGrid, halo_width: f64, mode: ExchangeMode) -> Self {
        let ranks = grid.ranks();
        Self {
            grid,
            halo_width,
            mode,
            partners: Vec::new(),
            migrations_to_partners: 0,
            migrations_to_all: 0,
            send: vec![Vec::new(); ranks],
            recv_counts: vec![0; ranks],
        }
    }

    /// Ghosts this rank holds.
    pub fn ghost_count(&self) -> usize {
        self.recv_counts.iter().sum()
    }

    /// Ghost copies this rank sends per exchange.
    pub fn sent_count(&self) -> usize {
        self.send.iter().map(Vec::len).sum()
    }

    /// The ranks this rank trades ghosts with since the last rebuild.
    pub fn partners(&self) -> &[usize] {
        &self.partners
    }

    /// Send `out[r]` to each rank r and receive, by `mode`: to `partners`
    /// point to point, or all-to-all.
    fn send_and_receive(
        &self,
        domain: &Domain,
        partners: &[usize],
        out: &[Vec<f64>],
        expected: Option<&[usize]>,
    ) -> (Vec<f64>, Vec<usize>) {
        match self.mode {
            ExchangeMode::Partners => domain.exchange_with_partners(partners, out, expected),
            ExchangeMode::AllToAll => domain.exchange_with_counts(out, expected),
        }
    }

    /// Drop the ghosts, keep only the owned particles of this rank's slab and
    /// send the others to their owners. Every rank must call this.
    pub fn migrate<const D: usize>(&mut self, domain: &Domain, p: &mut Particles<D>) {
        p.drop_ghosts();
        self.recv_counts.iter_mut().for_each(|c| *c = 0);
        self.send.iter_mut().for_each(Vec::clear);
        if domain.size == 1 {
            return;
        }
        let me = domain.rank as usize;
        let mut out = vec![Vec::new(); self.grid.ranks()];
        let keep: Vec<bool> = (0..p.n_owned)
            .map(|i| {
                let owner = self.grid.owner(p.position[i].as_slice());
                if owner != me {
                    pack_owned(p, i, &mut out[owner]);
                }
                owner == me
            })
            .collect();
        p.retain_owned(&keep);
        // Between rebuilds particles move less than the halo width, to a
        // partner; after the faces moved they may need any rank. One flag
        // over all ranks keeps every rank on the same path.
        let partners = self.grid.partners(me, self.halo_width);
        let beyond = (0..out.len()).any(|r| !out[r].is_empty() && !partners.contains(&r));
        let arrived = if self.mode == ExchangeMode::Partners && !domain.any(beyond) {
            self.migrations_to_partners += 1;
            domain.exchange_with_partners(&partners, &out, None).0
        } else {
            self.migrations_to_all += 1;
            domain.exchange(&out, None)
        };
        for rec in arrived.chunks_exact(owned_record::<D>()) {
            unpack_owned(rec, p);
        }
        p.fit_derived();
    }

    /// Make the halo plan and receive the ghosts: every owned particle goes
    /// to each rank whose box, widened by the halo width, contains it.
    /// Every rank must call this.
    pub fn build_halo<const D: usize>(&mut self, domain: &Domain, p: &mut Particles<D>) {
        p.drop_ghosts();
        let ranks = self.grid.ranks();
        self.send = vec![Vec::new(); ranks];
        self.recv_counts = vec![0; ranks];
        if domain.size == 1 {
            p.fit_derived();
            return;
        }
        let me = domain.rank as usize;
        let grid = &self.grid;
        self.send = plan_by(ranks, me, &p.position[..p.n_owned], |x| {
            grid.ranks_within(x.as_slice(), self.halo_width)
        });
        self.partners = grid.partners(me, self.halo_width);
        let out: Vec<Vec<f64>> = self
            .send
            .iter()
            .map(|list| {
                let mut rec = Vec::with_capacity(list.len() * ghost_record::<D>());
                for &i in list {
                    let i = i as usize;
                    rec.push(f64::from_bits(p.id[i]));
                    rec.push(kind_code(p.kind[i]));
                    rec.push(p.mass[i]);
                    push_vector(&mut rec, &p.position[i]);
                    push_vector(&mut rec, &p.velocity[i]);
                }
                rec
            })
            .collect();
        let (arrived, counts) = self.send_and_receive(domain, &self.partners, &out, None);
        let len = ghost_record::<D>();
        self.recv_counts = counts.iter().map(|c| c / len).collect();
        for rec in arrived.chunks_exact(len) {
            p.push_ghost(
                rec[0].to_bits(),
                kind_of(rec[1]),
                rec[2],
                read_vector(&rec[3..]),
                read_vector(&rec[3 + D..]),
            );
        }
        p.fit_derived();
    }

    /// Send `width` values per ghost, produced by `pack` from the owned
    /// particle, and hand each ghost's values to `unpack` (ghost index, values).
    fn exchange_fields<const D: usize>(
        &self,
        domain: &Domain,
        p: &mut Particles<D>,
        width: usize,
        pack: impl Fn(&Particles<D>, usize, &mut Vec<f64>),
        mut unpack: impl FnMut(&mut Particles<D>, usize, &[f64]),
    ) {
        if domain.size == 1 {
            return;
        }
        let out: Vec<Vec<f64>> = self
            .send
            .iter()
            .map(|list| {
                let mut rec = Vec::with_capacity(list.len() * width);
                for &i in list {
                    pack(p, i as usize, &mut rec);
                }
                rec
            })
            .collect();
        let expected: Vec<usize> = self.recv_counts.iter().map(|c| c * width).collect();
        let (arrived, _) = self.send_and_receive(domain, &self.partners, &out, Some(&expected));
        let first = p.n_owned;
        for (k, rec) in arrived.chunks_exact(width).enumerate() {
            unpack(p, first + k, rec);
        }
    }

    /// Between rebuilds: the ghosts' new positions and (predicted) velocities.
    pub fn update_halo<const D: usize>(&self, domain: &Domain, p: &mut Particles<D>) {
        self.exchange_fields(
            domain,
            p,
            2 * D,
            |p, i, out| {
                push_vector(out, &p.position[i]);
                push_vector(out, &p.velocity[i]);
            },
            |p, g, rec| {
                p.position[g] = read_vector(rec);
                p.velocity[g] = read_vector(&rec[D..]);
            },
        );
    }

    /// After a pass: the fields it declares (`particles::Field`), for every
    /// ghost, in the order given. Nothing is sent when the list is empty.
    pub fn exchange_declared<const D: usize>(&self, domain: &Domain, p: &mut Particles<D>, fields: &[Field]) {
        if fields.is_empty() {
            return;
        }
        let width = fields.iter().map(|f| f.width(D)).sum();
        self.exchange_fields(
            domain,
            p,
            width,
            |p, i, out| {
                for &f in fields {
                    p.pack_field(f, i, out);
                }
            },
            |p, g, rec| {
                let mut at = 0;
                for &f in fields {
                    let w = f.width(D);
                    p.unpack_field(f, g, &rec[at..at + w]);
                    at += w;
                }
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halo_plan_sends_particles_near_faces_to_their_neighbours() {
        // Rank 1 owns [0, 10); halo width 3.
        let slabs = Slabs::from_inner_faces(0, &[0.0, 10.0]);
        let x = [0.5, 2.9, 3.0, 5.0, 7.0, 7.1, 9.99];
        let plan = halo_plan(&slabs, 1, 3.0, &x);
        assert_eq!(plan[0], vec![0, 1]); // within 3 of the face at 0 (x < 3)
        assert!(plan[1].is_empty()); // never to itself
        assert_eq!(plan[2], vec![4, 5, 6]); // x >= 10 - 3
    }

    #[test]
    fn halo_plan_reaches_past_slabs_thinner_than_the_halo() {
        // Ranks 1 and 2 are 1 wide, rank 3 is empty (zero width at 2), rank 4
        // starts at 2; halo width 2.5. A particle of rank 0 goes to every rank
        // whose slab starts less than 2.5 above it.
        let slabs = Slabs::from_inner_faces(0, &[0.0, 1.0, 2.0, 2.0]);
        let plan = halo_plan(&slabs, 0, 2.5, &[-0.4, -1.0, -3.0]);
        assert_eq!(plan[1], vec![0, 1]);
        assert_eq!(plan[2], vec![0, 1]);
        assert_eq!(plan[3], vec![0]);
        assert_eq!(plan[4], vec![0]);
        // An empty rank sends nothing and needs no special case.
        let from_empty = halo_plan(&slabs, 3, 2.5, &[]);
        assert!(from_empty.iter().all(Vec::is_empty));
    }

    #[test]
    fn owned_record_round_trips_bit_for_bit() {
        let mut p = Particles::<3>::default();
        let x = SVector::<f64, 3>::new(0.1, -2.0, 1e-300);
        let v = SVector::<f64, 3>::new(-0.0, 3.5, f64::MIN_POSITIVE);
        p.push(u64::MAX - 3, Kind::Wall, -1, 1.25, x, v, 0.7);
        p.acceleration[0] = SVector::<f64, 3>::new(1.0, 2.0, 3.0);
        p.energy_rate[0] = -4.0;
        let mut rec = Vec::new();
        pack_owned(&p, 0, &mut rec);
        assert_eq!(rec.len(), owned_record::<3>());
        let mut q = Particles::<3>::default();
        unpack_owned(&rec, &mut q);
        assert_eq!(q.id[0], u64::MAX - 3);
        assert_eq!(q.kind[0], Kind::Wall);
        assert_eq!(q.origin[0], -1);
        assert_eq!(q.position[0], x);
        assert_eq!(q.velocity[0][0].to_bits(), (-0.0f64).to_bits());
        assert_eq!(q.acceleration[0], p.acceleration[0]);
        assert_eq!(q.energy_rate[0], -4.0);
    }
}
