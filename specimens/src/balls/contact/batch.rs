//! The lane-batched ball–ball contact kernel: the per-contact step of the [`super`] module
//! docs, restructured into stages over blocks of [`LANES`] contacts so the arithmetic runs as
//! straight-line loops over struct-of-arrays lanes (packed `vsqrtpd`, `vdivpd`, mul/add).
//!
//! 1. **gather** (scalar): each contact's positions, velocities, spins, radii, masses and
//!    stored frame into the lanes;
//! 2. **geometry, transport, kinematics** (lanes): minimum image, distance, normal, gap, lever
//!    arms, inertial mass, twist, the fast path of [`super::frame::transport`] with selects,
//!    the relative velocity and the increments `du`, `dθ` in the new frame;
//! 3. **law** (scalar): the activity test and the unchanged [`ContactModel::step`] per contact;
//! 4. **loads** (lanes): forces and moments back to global components, lever-arm torques;
//!    then the outputs and frames are stored.
//!
//! **Bit-identical** to the per-contact kernel ([`super::ForceKernel::chunk`]): every lane
//! performs the same IEEE operations in the same order (Rust neither fuses `a·b + c` into an
//! FMA nor reassociates), so vector and scalar code give the same bits. Lanes whose contact
//! needs a cold branch of the per-contact code — an image beyond `3L/2`, coincident centres,
//! a flipped or NaN normal, a twist of 1e-2 rad or more (exact `sin_cos`), a frame whose
//! length left `(0.5, 2)` — are flagged in stage 2 and stepped by the per-contact code itself
//! in stage 3; the frame of a contact whose normal did not change and that has no twist is
//! kept bit for bit by a select (the per-contact code returns early there). A block shorter
//! than [`LANES`] (the tail of a chunk) runs its arithmetic over all lanes and uses the first
//! `len` (the others hold values of an earlier block, or zeros: their results are unused).

use super::frame_store::{FrameBlock, LANES, Lanes, V3};
use super::{ContactOutput, ForceKernel, PREFETCH_MIN_BALLS, caps, prefetch};
use crate::cycle::StiffnessTerms;
use crate::domain::image_axis;
use contact_api::{ContactEnds, ContactGeometry, ContactModel, Events, StepInput};
use std::cell::Cell;

// Stage 3 keeps one bit per lane in a `u32`.
const _: () = assert!(LANES <= 32);

/// The scratch of one block (struct of arrays), one per thread ([`BLOCK`]).
struct Block {
    // Stage 1 (gathered).
    /// `x_j − x_i`, then its minimum image (the branch vector, m).
    d: V3,
    vi: V3,
    vj: V3,
    wi: V3,
    wj: V3,
    ri: Lanes,
    rj: Lanes,
    mi: Lanes,
    mj: Lanes,
    // Stage 2 (the stored frame is read in place, from the contacts' `FrameBlock`).
    /// Image shift of ball j, as floats (−1, 0, 1).
    shift: V3,
    /// Unit normal from the geometry.
    n: V3,
    gap: Lanes,
    a1: Lanes,
    a2: Lanes,
    twist: Lanes,
    /// Inertial mass `m1·m2/(m1 + m2)` (kg).
    mass: Lanes,
    /// The transported frame.
    fnorm: V3,
    ft1: V3,
    ft2: V3,
    du: V3,
    dth: V3,
    /// Non-zero when the lane needs the per-contact code (a cold branch).
    cold: [u64; LANES],
    // Stage 3.
    /// The law's force and moment (frame components).
    fl: V3,
    ml: V3,
    active: [bool; LANES],
    events: [Events; LANES],
    // Stage 4.
    f: V3,
    tq1: V3,
    tq2: V3,
}

impl Block {
    const fn new() -> Self {
        let z = [0.0; LANES];
        Block {
            d: V3::ZERO,
            vi: V3::ZERO,
            vj: V3::ZERO,
            wi: V3::ZERO,
            wj: V3::ZERO,
            ri: z,
            rj: z,
            mi: z,
            mj: z,
            shift: V3::ZERO,
            n: V3::ZERO,
            gap: z,
            a1: z,
            a2: z,
            twist: z,
            mass: z,
            fnorm: V3::ZERO,
            ft1: V3::ZERO,
            ft2: V3::ZERO,
            du: V3::ZERO,
            dth: V3::ZERO,
            cold: [0; LANES],
            fl: V3::ZERO,
            ml: V3::ZERO,
            active: [false; LANES],
            events: [Events::NONE; LANES],
            f: V3::ZERO,
            tq1: V3::ZERO,
            tq2: V3::ZERO,
        }
    }
}

impl Block {
    /// The ball–ball geometry of lane `l` handed to the model.
    #[inline(always)]
    fn geometry(&self, l: usize) -> ContactGeometry {
        ContactGeometry {
            gap: self.gap[l],
            ends: ContactEnds::BallBall {
                r1: self.ri[l],
                r2: self.rj[l],
            },
        }
    }
}

/// The lanes whose bit is set in `mask`, in increasing order: one loop exit per mask, not a
/// data-dependent branch per lane.
#[inline(always)]
fn set_lanes(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            l
        })
    })
}

thread_local! {
    /// Each thread's block scratch, reused by every chunk it steps: allocated at a thread's
    /// first chunk, never cleared (every lane a stage reads was written before, by this block
    /// or an earlier one).
    static BLOCK: Cell<Option<Box<Block>>> = const { Cell::new(None) };
}

/// Stage 2a: minimum image, distance, normal, gap, lever arms, twist, inertial mass; flags
/// far images and coincident centres as cold.
#[inline(always)]
fn geometry<const K: u8>(b: &mut Block, len: [f64; 3], reach: [f64; 3], dt: f64) {
    let far = [3.0 * reach[0], 3.0 * reach[1], 3.0 * reach[2]];
    for l in 0..LANES {
        let (dx, dy, dz) = (b.d.x[l], b.d.y[l], b.d.z[l]);
        let is_far = (dx.abs() > far[0]) | (dy.abs() > far[1]) | (dz.abs() > far[2]);
        let (x, sx) = image_axis(dx, reach[0], len[0]);
        let (y, sy) = image_axis(dy, reach[1], len[1]);
        let (z, sz) = image_axis(dz, reach[2], len[2]);
        b.d.x[l] = x;
        b.d.y[l] = y;
        b.d.z[l] = z;
        b.shift.x[l] = sx;
        b.shift.y[l] = sy;
        b.shift.z[l] = sz;
        // `Vector3::norm`: √((x² + y²) + z²).
        let dist = (x * x + y * y + z * z).sqrt();
        let inv = 1.0 / dist;
        let (nx, ny, nz) = (x * inv, y * inv, z * inv);
        b.n.x[l] = nx;
        b.n.y[l] = ny;
        b.n.z[l] = nz;
        let (r1, r2) = (b.ri[l], b.rj[l]);
        let gap = dist - r1 - r2;
        b.gap[l] = gap;
        b.a1[l] = r1 + 0.5 * gap;
        b.a2[l] = r2 + 0.5 * gap;
        let (sx, sy, sz) = (
            b.wi.x[l] + b.wj.x[l],
            b.wi.y[l] + b.wj.y[l],
            b.wi.z[l] + b.wj.z[l],
        );
        b.twist[l] = 0.5 * (sx * nx + sy * ny + sz * nz) * dt;
        if caps::mass(K) {
            let (m1, m2) = (b.mi[l], b.mj[l]);
            b.mass[l] = m1 * m2 / (m1 + m2);
        }
        // The per-contact code takes `frame.normal` when `dist ≤ 1e-300` (or NaN).
        b.cold[l] = u64::from(is_far | (dist <= 1e-300) | dist.is_nan());
    }
}

/// Stage 2b: the fast path of [`super::frame::transport`] for every lane, the stored frame
/// kept where the normal is unchanged and there is no twist; flags the lanes that need its
/// fallbacks as cold.
#[inline(always)]
fn transport(b: &mut Block, stored: &FrameBlock) {
    const S3: f64 = 1.0 / 6.0;
    const S5: f64 = 1.0 / 20.0;
    const C4: f64 = 1.0 / 12.0;
    for l in 0..LANES {
        let (n0x, n0y, n0z) = (stored.n.x[l], stored.n.y[l], stored.n.z[l]);
        let (nx, ny, nz) = (b.n.x[l], b.n.y[l], b.n.z[l]);
        let (tx, ty, tz) = (stored.t1.x[l], stored.t1.y[l], stored.t1.z[l]);
        let tw = b.twist[l];
        let keep = (n0x == nx) & (n0y == ny) & (n0z == nz) & (tw == 0.0);
        let c = n0x * nx + n0y * ny + n0z * nz;
        let flipped = c.is_nan() | (c <= -1.0 + 1e-12);
        let k = (nx * tx + ny * ty + nz * tz) / (1.0 + c);
        let ux = tx - (n0x + nx) * k;
        let uy = ty - (n0y + ny) * k;
        let uz = tz - (n0z + nz) * k;
        let dd = nx * ux + ny * uy + nz * uz;
        let (ux, uy, uz) = (ux - nx * dd, uy - ny * dd, uz - nz * dd);
        // v = n × u.
        let vx = ny * uz - nz * uy;
        let vy = nz * ux - nx * uz;
        let vz = nx * uy - ny * ux;
        let p2 = tw * tw;
        let s = tw * (1.0 - p2 * S3 * (1.0 - p2 * S5));
        let co = 1.0 - p2 * 0.5 * (1.0 - p2 * C4);
        let turn = tw != 0.0;
        // `sin_cos` where the per-contact code takes it: |φ| ≥ 1e-2, or NaN.
        let large = turn & ((tw.abs() >= 1e-2) | tw.is_nan());
        let t1x = if turn { ux * co + vx * s } else { ux };
        let t1y = if turn { uy * co + vy * s } else { uy };
        let t1z = if turn { uz * co + vz * s } else { uz };
        let t2x = if turn { vx * co - ux * s } else { vx };
        let t2y = if turn { vy * co - uy * s } else { vy };
        let t2z = if turn { vz * co - uz * s } else { vz };
        let q = t1x * t1x + t1y * t1y + t1z * t1z;
        let off = !(q > 0.5 && q < 2.0);
        let g = 1.5 - 0.5 * q;
        b.fnorm.x[l] = if keep { n0x } else { nx };
        b.fnorm.y[l] = if keep { n0y } else { ny };
        b.fnorm.z[l] = if keep { n0z } else { nz };
        b.ft1.x[l] = if keep { tx } else { t1x * g };
        b.ft1.y[l] = if keep { ty } else { t1y * g };
        b.ft1.z[l] = if keep { tz } else { t1z * g };
        b.ft2.x[l] = if keep { stored.t2.x[l] } else { t2x * g };
        b.ft2.y[l] = if keep { stored.t2.y[l] } else { t2y * g };
        b.ft2.z[l] = if keep { stored.t2.z[l] } else { t2z * g };
        b.cold[l] |= u64::from(!keep & (flipped | large | off));
    }
}

/// Stage 2c: relative velocity at the contact point and the increments `du = v_rel·Δt`,
/// `dθ = (ω2 − ω1)·Δt` in the transported frame.
#[inline(always)]
fn kinematics<const K: u8>(b: &mut Block, image_vel: [f64; 3], dt: f64) {
    for l in 0..LANES {
        let (nx, ny, nz) = (b.n.x[l], b.n.y[l], b.n.z[l]);
        let (a1, a2) = (b.a1[l], b.a2[l]);
        let (w1x, w1y, w1z) = (b.wi.x[l], b.wi.y[l], b.wi.z[l]);
        let (w2x, w2y, w2z) = (b.wj.x[l], b.wj.y[l], b.wj.z[l]);
        let v2x = b.vj.x[l] + b.shift.x[l] * image_vel[0];
        let v2y = b.vj.y[l] + b.shift.y[l] * image_vel[1];
        let v2z = b.vj.z[l] + b.shift.z[l] * image_vel[2];
        // ω2 × (n·(−a2)) and ω1 × (n·a1).
        let na2 = -a2;
        let (px, py, pz) = (nx * na2, ny * na2, nz * na2);
        let (c2x, c2y, c2z) = (
            w2y * pz - w2z * py,
            w2z * px - w2x * pz,
            w2x * py - w2y * px,
        );
        let (qx, qy, qz) = (nx * a1, ny * a1, nz * a1);
        let (c1x, c1y, c1z) = (
            w1y * qz - w1z * qy,
            w1z * qx - w1x * qz,
            w1x * qy - w1y * qx,
        );
        let ex = (v2x + c2x - b.vi.x[l] - c1x) * dt;
        let ey = (v2y + c2y - b.vi.y[l] - c1y) * dt;
        let ez = (v2z + c2z - b.vi.z[l] - c1z) * dt;
        let (fx, fy, fz) = (b.fnorm.x[l], b.fnorm.y[l], b.fnorm.z[l]);
        let (sx, sy, sz) = (b.ft1.x[l], b.ft1.y[l], b.ft1.z[l]);
        let (tx, ty, tz) = (b.ft2.x[l], b.ft2.y[l], b.ft2.z[l]);
        b.du.x[l] = fx * ex + fy * ey + fz * ez;
        b.du.y[l] = sx * ex + sy * ey + sz * ez;
        b.du.z[l] = tx * ex + ty * ey + tz * ez;
        if caps::rotation(K) {
            let (rx, ry, rz) = ((w2x - w1x) * dt, (w2y - w1y) * dt, (w2z - w1z) * dt);
            b.dth.x[l] = fx * rx + fy * ry + fz * rz;
            b.dth.y[l] = sx * rx + sy * ry + sz * rz;
            b.dth.z[l] = tx * rx + ty * ry + tz * rz;
        }
    }
}

/// Stage 4: force and moment to global components, `n × F`, and the two torques
/// `(n×F)·a1 + M`, `(n×F)·a2 − M`.
#[inline(always)]
fn loads<const K: u8>(b: &mut Block) {
    for l in 0..LANES {
        let (fx, fy, fz) = (b.fnorm.x[l], b.fnorm.y[l], b.fnorm.z[l]);
        let (sx, sy, sz) = (b.ft1.x[l], b.ft1.y[l], b.ft1.z[l]);
        let (tx, ty, tz) = (b.ft2.x[l], b.ft2.y[l], b.ft2.z[l]);
        let (a, bb, c) = (b.fl.x[l], b.fl.y[l], b.fl.z[l]);
        let gx = fx * a + sx * bb + tx * c;
        let gy = fy * a + sy * bb + ty * c;
        let gz = fz * a + sz * bb + tz * c;
        let (nx, ny, nz) = (b.n.x[l], b.n.y[l], b.n.z[l]);
        let (cx, cy, cz) = (ny * gz - nz * gy, nz * gx - nx * gz, nx * gy - ny * gx);
        let (a1, a2) = (b.a1[l], b.a2[l]);
        b.f.x[l] = gx;
        b.f.y[l] = gy;
        b.f.z[l] = gz;
        if caps::rotation(K) {
            let (a, bb, c) = (b.ml.x[l], b.ml.y[l], b.ml.z[l]);
            let mx = fx * a + sx * bb + tx * c;
            let my = fy * a + sy * bb + ty * c;
            let mz = fz * a + sz * bb + tz * c;
            b.tq1.x[l] = cx * a1 + mx;
            b.tq1.y[l] = cy * a1 + my;
            b.tq1.z[l] = cz * a1 + mz;
            b.tq2.x[l] = cx * a2 - mx;
            b.tq2.y[l] = cy * a2 - my;
            b.tq2.z[l] = cz * a2 - mz;
        } else {
            // A momentless law: both torques are the lever arms' alone.
            b.tq1.x[l] = cx * a1;
            b.tq1.y[l] = cy * a1;
            b.tq1.z[l] = cz * a1;
            b.tq2.x[l] = cx * a2;
            b.tq2.y[l] = cy * a2;
            b.tq2.z[l] = cz * a2;
        }
    }
}

/// Stage 4b: the transported frame into the lanes of `stepped` (bit `l` for lane `l`); the
/// other lanes keep theirs (idle lanes, cold lanes the per-contact code already stored, and
/// lanes past the last contact).
#[inline(always)]
fn store_frames(b: &Block, stored: &mut FrameBlock, stepped: u32) {
    // All-ones where the lane takes the new frame: a bitwise blend, which vectorises
    // (a per-lane shift of `stepped` inside the loops did not).
    let mut mask = [0u64; LANES];
    for (l, m) in mask.iter_mut().enumerate() {
        *m = 0u64.wrapping_sub(u64::from((stepped >> l) & 1));
    }
    let pairs = [
        (&b.fnorm, &mut stored.n),
        (&b.ft1, &mut stored.t1),
        (&b.ft2, &mut stored.t2),
    ];
    for (new, old) in pairs {
        for (new, old) in [
            (&new.x, &mut old.x),
            (&new.y, &mut old.y),
            (&new.z, &mut old.z),
        ] {
            for l in 0..LANES {
                let m = mask[l];
                old[l] = f64::from_bits((new[l].to_bits() & m) | (old[l].to_bits() & !m));
            }
        }
    }
}

impl<M: ContactModel> ForceKernel<'_, M> {
    /// The lane-batched build of [`ForceKernel::chunk`] (module docs): the same results bit
    /// for bit. A priming step (zero increments) takes the per-contact code.
    #[inline(always)]
    pub(super) fn chunk_batched<const TS: bool, const K: u8>(
        &self,
        base: usize,
        states: &mut [M::State],
        frames: &mut [FrameBlock],
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        debug_assert!(base.is_multiple_of(LANES));
        if self.prime {
            return self.chunk::<TS, K>(base, states, frames, outputs, terms);
        }
        // Taken out of the thread-local and put back (a closure would be compiled without
        // the caller's target features); allocated once per thread.
        let mut b = BLOCK.take().unwrap_or_else(|| Box::new(Block::new()));
        let n = outputs.len();
        let mut start = 0;
        while start < n {
            let end = n.min(start + LANES);
            let terms = if TS { &mut terms[start..end] } else { &mut [] };
            self.block::<TS, K>(
                &mut b,
                base + start,
                &mut states[start..end],
                &mut frames[start / LANES],
                &mut outputs[start..end],
                terms,
            );
            start = end;
        }
        BLOCK.set(Some(b));
    }

    /// Contacts `c0..c0 + outputs.len()` (at most [`LANES`], the first lanes of `frames`)
    /// through the four stages.
    #[inline(always)]
    fn block<const TS: bool, const K: u8>(
        &self,
        b: &mut Block,
        c0: usize,
        states: &mut [M::State],
        frames: &mut FrameBlock,
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        let len = outputs.len();
        debug_assert!(len <= LANES);
        let pairs = &self.pairs[c0..c0 + len];
        let models = self.models.range(c0, len);
        let dt = self.dt;
        // The next block's second balls, at indices no hardware prefetcher predicts: their
        // loads are in flight while this block runs ([`prefetch`]); only where the balls
        // outgrow the cache ([`PREFETCH_MIN_BALLS`]).
        let next = if self.pos.len() >= PREFETCH_MIN_BALLS {
            (c0 + len).min(self.pairs.len())..(c0 + len + LANES).min(self.pairs.len())
        } else {
            0..0
        };
        for p in &self.pairs[next] {
            let j = p[1] as usize;
            prefetch(&self.pos[j]);
            prefetch(&self.vel[j]);
            prefetch(&self.spin[j]);
            prefetch(&self.radius[j]);
            if caps::mass(K) {
                prefetch(&self.mass[j]);
            }
        }
        // Stage 1: gather.
        for (l, p) in pairs.iter().enumerate() {
            let (i, j) = (p[0] as usize, p[1] as usize);
            b.d.set(l, &(self.pos[j] - self.pos[i]));
            b.vi.set(l, &self.vel[i]);
            b.vj.set(l, &self.vel[j]);
            b.wi.set(l, &self.spin[i]);
            b.wj.set(l, &self.spin[j]);
            b.ri[l] = self.radius[i];
            b.rj[l] = self.radius[j];
            if caps::mass(K) {
                b.mi[l] = self.mass[i];
                b.mj[l] = self.mass[j];
            }
        }
        // Stage 2: lanes.
        let (len3, reach, image_vel) = self.image.lane_constants();
        geometry::<K>(b, len3, reach, dt);
        transport(b, frames);
        kinematics::<K>(b, image_vel, dt);
        // Stage 3: sort the lanes into masks without a branch per lane (which lane is cold,
        // idle or stepped is data-dependent, so per-lane branches mispredict): then each
        // group is walked by its set bits, one loop exit per group and block.
        let full = if len == LANES {
            u32::MAX
        } else {
            (1u32 << len) - 1
        };
        let (mut cold, mut idle) = (0u32, 0u32);
        for l in 0..len {
            let geometry = b.geometry(l);
            // `&`, not `&&`: both sides are cheap queries, and no branch is wanted here.
            let rest = !outputs[l].active & !models[l].is_active(&states[l], &geometry);
            cold |= u32::from(b.cold[l] != 0) << l;
            idle |= u32::from(rest) << l;
        }
        // A cold lane's geometry is the per-contact code's business.
        let idle = idle & !cold;
        let stepped = full & !cold & !idle;
        for l in set_lanes(cold) {
            let mut frame = frames.get(l);
            let (model, state, out) = (&models[l], &mut states[l], &mut outputs[l]);
            self.contact_cold::<TS, K>(c0 + l, model, state, &mut frame, out, terms, l);
            frames.set(l, &frame);
        }
        // The contract: a contact that was inactive and still is needs no law call and
        // carries nothing; its frame is transported when it becomes active again.
        for l in set_lanes(idle) {
            outputs[l] = ContactOutput {
                branch: b.d.get(l),
                gap: b.gap[l],
                ..Default::default()
            };
            if TS {
                terms[l].set_unused();
            }
        }
        for l in set_lanes(stepped) {
            let (model, state) = (&models[l], &mut states[l]);
            let gap = b.gap[l];
            let input = StepInput {
                geometry: b.geometry(l),
                du: b.du.get(l),
                dtheta: if caps::rotation(K) {
                    b.dth.get(l)
                } else {
                    caps::UNREAD_VECTOR
                },
                inertial_mass: if caps::mass(K) { b.mass[l] } else { f64::NAN },
                dt,
                elastic_only: false,
                energies: self.energies,
            };
            let r = model.step(state, &input, &self.ctx);
            if TS {
                terms[l] = if r.active {
                    let st = model.effective_stiffness(state, &input.geometry);
                    StiffnessTerms::of(&st, &b.fnorm.get(l), gap)
                } else {
                    StiffnessTerms::UNUSED
                };
            }
            b.fl.set(l, &r.force);
            if caps::rotation(K) {
                b.ml.set(l, &r.moment);
            }
            b.active[l] = r.active;
            b.events[l] = r.events;
        }
        // Stage 4: loads, the transported frames of the stepped lanes (in place, as selects
        // over all lanes: packed), then their outputs.
        loads::<K>(b);
        store_frames(b, frames, stepped);
        for l in set_lanes(stepped) {
            outputs[l] = ContactOutput {
                force: b.f.get(l),
                torque1: b.tq1.get(l),
                torque2: b.tq2.get(l),
                branch: b.d.get(l),
                gap: b.gap[l],
                active: b.active[l],
                events: b.events[l],
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Balls;
    use crate::contact::ContactSet;
    use crate::domain::Domain;
    use contact_api::ContactFrame;
    use models::Linear;
    use nalgebra::Vector3;

    /// Which build of the batched kernel a run uses.
    #[derive(Clone, Copy, Debug)]
    enum Build {
        PerContact,
        Batched,
        #[cfg(target_arch = "x86_64")]
        Avx2,
        #[cfg(target_arch = "x86_64")]
        Avx512,
    }

    /// The builds this CPU can run.
    fn builds() -> Vec<Build> {
        #[allow(unused_mut)]
        let mut b = vec![Build::Batched];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                b.push(Build::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                b.push(Build::Avx512);
            }
        }
        b
    }

    /// One step of every contact of `set` with `build`, the list cut into the chunks that
    /// start at `cuts` (block boundaries, as the solver's tasks; the last chunk ends in a short
    /// block); returns the timestep terms (`TS`), formatted.
    fn step<const TS: bool, const K: u8>(
        set: &mut ContactSet<Linear>,
        balls: &Balls,
        domain: &Domain,
        build: Build,
        cuts: &[usize],
    ) -> Vec<String> {
        let k = ForceKernel {
            pos: balls.pos(),
            vel: balls.vel(),
            spin: balls.spin(),
            radius: balls.radius(),
            mass: balls.mass(),
            image: domain.image_kernel(),
            ctx: (),
            dt: 1e-6,
            prime: false,
            pairs: &set.pairs,
            models: set.models.view(),
            energies: true,
        };
        let n = set.pairs.len();
        let mut terms = vec![StiffnessTerms::UNUSED; if TS { n } else { 0 }];
        let mut bounds: Vec<usize> = cuts.iter().copied().filter(|&c| c < n).collect();
        bounds.push(n);
        for w in bounds.windows(2) {
            let (a, e) = (w[0], w[1]);
            let (st, fr, out) = (
                &mut set.states[a..e],
                &mut set.frames.blocks_mut()[a / LANES..e.div_ceil(LANES)],
                &mut set.outputs[a..e],
            );
            let tm = if TS { &mut terms[a..e] } else { &mut [][..] };
            match build {
                Build::PerContact => k.chunk::<TS, K>(a, st, fr, out, tm),
                Build::Batched => k.chunk_batched::<TS, K>(a, st, fr, out, tm),
                // SAFETY: `builds()` lists these only when the CPU has the feature.
                #[cfg(target_arch = "x86_64")]
                Build::Avx2 => unsafe { k.chunk_avx2::<TS, K>(a, st, fr, out, tm) },
                // SAFETY: as above.
                #[cfg(target_arch = "x86_64")]
                Build::Avx512 => unsafe { k.chunk_avx512::<TS, K>(a, st, fr, out, tm) },
            }
        }
        terms.iter().map(|t| format!("{t:?}")).collect()
    }

    /// Every output, frame and state of `set`, as bits.
    fn bits(set: &ContactSet<Linear>) -> (Vec<u64>, Vec<u8>) {
        let v = |v: &Vector3<f64>| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let mut out = Vec::new();
        for (o, f) in set.outputs.iter().zip(set.frames.iter()) {
            for w in [&o.force, &o.torque1, &o.torque2, &o.branch] {
                out.extend(v(w));
            }
            out.extend([o.gap.to_bits(), u64::from(o.active), u64::from(o.events.0)]);
            for w in [&f.normal, &f.t1, &f.t2] {
                out.extend(v(w));
            }
        }
        (out, postcard::to_allocvec(&set.states).unwrap())
    }

    /// The solver of the moving test packing after 30 cycles (contacts with history, some
    /// inactive), with contacts set up for every cold lane of stage 2 and for the kept frame.
    fn prepared() -> (ContactSet<Linear>, Balls, Domain) {
        let s = crate::test_packing::cycled_solver(5, 30);
        let domain = s.domain().clone();
        let mut balls = s.balls().clone();
        let mut set = s.contacts().clone();
        let n = set.len();
        let active: Vec<usize> = (0..n).filter(|&c| set.outputs[c].active).collect();
        assert!(
            active.len() > 100 && active.len() + 50 < n,
            "{} of {n}",
            active.len()
        );
        // Pick active contacts with four distinct balls each, spread over the list.
        let mut used = std::collections::BTreeSet::new();
        let mut pick = |from: usize| {
            let c = active[from..]
                .iter()
                .copied()
                .find(|&c| {
                    let p = set.pairs[c];
                    !used.contains(&p[0]) && !used.contains(&p[1])
                })
                .unwrap();
            used.insert(set.pairs[c][0]);
            used.insert(set.pairs[c][1]);
            c
        };
        let (flip, twist, keep, far, same) = (
            pick(3),
            pick(active.len() / 5),
            pick(2 * active.len() / 5),
            pick(3 * active.len() / 5),
            pick(4 * active.len() / 5),
        );
        let image = domain.image_kernel();
        let normal = |balls: &Balls, c: usize| {
            let p = set.pairs[c];
            let (i, j) = (p[0] as usize, p[1] as usize);
            let (d, _) = image.min_image_f(&(balls.pos()[j] - balls.pos()[i]));
            d * (1.0 / d.norm())
        };
        // A flipped stored normal (c = −1: the contract transport).
        let n_flip = normal(&balls, flip);
        set.frames.set(flip, &ContactFrame::from_normal(-n_flip));
        // A twist of 0.05 rad in the step (exact sin_cos).
        let n_tw = normal(&balls, twist);
        let i = set.pairs[twist][0] as usize;
        balls.spin_mut()[i] += n_tw * 1e5;
        // Unchanged normal and no twist: the frame must stay as it is, bit for bit.
        let n_keep = normal(&balls, keep);
        let (i, j) = (set.pairs[keep][0] as usize, set.pairs[keep][1] as usize);
        balls.spin_mut()[i] = Vector3::new(3.0, -2.0, 1.0);
        balls.spin_mut()[j] = -balls.spin()[i];
        let mut fr = ContactFrame::from_normal(n_keep);
        fr.normal = n_keep;
        set.frames.set(keep, &fr);
        // A ball far outside the box (an image beyond 3L/2: the general minimum image).
        let j = set.pairs[far][1] as usize;
        balls.pos_mut()[j].x += 3e-2;
        // Coincident centres (the stored normal is kept).
        let (i, j) = (set.pairs[same][0] as usize, set.pairs[same][1] as usize);
        balls.pos_mut()[j] = balls.pos()[i];
        // The preconditions, as the per-contact code sees them.
        let dt = 1e-6;
        assert!(set.frames.get(flip).normal.dot(&normal(&balls, flip)) <= -1.0 + 1e-12);
        let p = set.pairs[twist];
        let w = balls.spin()[p[0] as usize] + balls.spin()[p[1] as usize];
        assert!((0.5 * w.dot(&normal(&balls, twist)) * dt).abs() >= 1e-2);
        let p = set.pairs[keep];
        let w = balls.spin()[p[0] as usize] + balls.spin()[p[1] as usize];
        assert!(normal(&balls, keep) == set.frames.get(keep).normal && w.dot(&n_keep) == 0.0);
        let p = set.pairs[far];
        let dx = balls.pos()[p[1] as usize].x - balls.pos()[p[0] as usize].x;
        assert!(dx.abs() > 1.5e-2);
        let p = set.pairs[same];
        assert_eq!(balls.pos()[p[0] as usize], balls.pos()[p[1] as usize]);
        (set, balls, domain)
    }

    /// The batched kernel, in every build and every capability set, gives the per-contact
    /// kernel's bits (outputs, frames, states, timestep terms) over several steps of a moving,
    /// spinning packing with history and inactive pairs, with lanes that take each cold branch
    /// and a kept frame, in chunks of one and of several blocks, the last ending in a short
    /// block. The linear law (no dashpot) declares no rotation, moments or mass, so the
    /// specialised kernel (`K = 0`) also gives the general one's bits, but for the sign of a
    /// zero torque component (`x + 0.0` of the general kernel's zero moment turns −0 into +0;
    /// a sum of loads is the same either way).
    #[test]
    fn batched_kernel_is_bit_identical_to_the_per_contact_one() {
        let (set0, balls, domain) = prepared();
        assert_ne!(set0.len() % LANES, 0);
        assert_eq!(
            crate::contact::caps::of(set0.clone().requirements()),
            0,
            "the linear law without dashpot requires nothing optional"
        );
        let cuts = [0, 32, 64, 320];
        let zero_signless = |set: &ContactSet<Linear>| {
            let mut set = set.clone();
            for o in &mut set.outputs {
                o.torque1 = o.torque1.map(|x| x + 0.0);
                o.torque2 = o.torque2.map(|x| x + 0.0);
            }
            bits(&set)
        };
        const ALL: u8 = crate::contact::caps::ALL;
        for build in builds() {
            let (mut a, mut b, mut c, mut d) =
                (set0.clone(), set0.clone(), set0.clone(), set0.clone());
            let mut bb = balls.clone();
            for step_no in 0..4 {
                if step_no % 2 == 0 {
                    step::<false, ALL>(&mut a, &bb, &domain, Build::PerContact, &cuts);
                    step::<false, ALL>(&mut b, &bb, &domain, build, &cuts);
                    step::<false, 0>(&mut c, &bb, &domain, Build::PerContact, &cuts);
                    step::<false, 0>(&mut d, &bb, &domain, build, &cuts);
                } else {
                    let ta = step::<true, ALL>(&mut a, &bb, &domain, Build::PerContact, &cuts);
                    let tb = step::<true, ALL>(&mut b, &bb, &domain, build, &cuts);
                    let tc = step::<true, 0>(&mut c, &bb, &domain, Build::PerContact, &cuts);
                    let td = step::<true, 0>(&mut d, &bb, &domain, build, &cuts);
                    assert_eq!(ta, tb, "{build:?}, step {step_no}: timestep terms");
                    assert_eq!(tc, td, "{build:?}, step {step_no}: timestep terms, K = 0");
                    assert_eq!(ta, tc, "{build:?}, step {step_no}: timestep terms, K = 0");
                }
                assert!(bits(&a) == bits(&b), "{build:?}, step {step_no}");
                assert!(bits(&c) == bits(&d), "{build:?}, step {step_no}, K = 0");
                assert!(
                    zero_signless(&a) == zero_signless(&c),
                    "{build:?}, step {step_no}: K = 0 against the general kernel"
                );
                // Move the balls a little (the normals change, inactive pairs come and go).
                let v: Vec<_> = bb.vel().to_vec();
                for (x, v) in bb.pos_mut().iter_mut().zip(&v) {
                    *x += v * 2e-4;
                }
            }
            assert!(a.outputs.iter().any(|o| o.force.norm() > 1e-3));
            assert!(a.outputs.iter().any(|o| o.torque1.norm() > 0.0));
        }
    }
}
