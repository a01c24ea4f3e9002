"""Compiled tracing of the self-motion of one flange pose over the arm-angle circle (``self_motion.py``).

Holding a flange pose, the solutions form curves in joint space (six equations, seven unknowns).
Starting from every root of a few complete solves, :func:`trace` walks each curve over the n sampled
arm angles psi_k in one kernel:

- **psi steps**: from the sample at psi_k, the predictor q + dpsi dq/dpsi (the tangent from the 7x7
  augmented Jacobian that Newton has just factored anyway) and Newton at psi_{k+-1}: about two Newton
  iterations per sample.
- **arc-length steps where psi steps fail** (a fold of the arm angle, where dq/dpsi blows up, or a
  near-singular stretch): pseudo-arclength continuation on the pose alone (the tangent is the null
  vector of the 6x7 Jacobian, the corrector Newton on [pose; t . (q - q_pred) = 0]) until the arm angle
  crosses the next sampled value, or turns back and crosses the current one again: the fold's partner,
  a new branch walked the other way.
- **through the limits** (optional): the curve is followed outside the joint limits too, so that a
  branch leaving the limits is picked up where it comes back; only samples inside the limits (with
  the +-2 pi turns of the long joints) are returned.

A walk stops where it reaches a sample already found (the curve has closed, or joins a walked one),
where neither kind of step converges, or after a step budget. :func:`assemble` turns the walked
samples (continuous, unwrapped joint values) into the in-limit solutions and their branches: one
branch per monotone stretch of the arm angle (between folds) and per whole-turn variant, split where
the variant leaves the limits.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _chain
from lattebot.robot import _vec as v3
from lattebot.robot._local import _dls
from lattebot.robot._pack import arm_er, arm_Fp, arm_FR, arm_H, arm_lower, arm_O, arm_S, arm_upper, arm_W0

_JIT = dict(cache=True, error_model="numpy")

#: Newton stops below this largest residual (m, rad); the returned bound is 1e-10.
STOP = 1e-12
#: Newton accepts without another evaluation after a step below this (rad): the residual is then of
#: the order of the step squared.
TINY = 1e-6
#: A psi step whose predictor moves a joint further than this (rad) goes by arc length instead.
PRED_MAX = 0.3
#: A psi step's Newton answer must lie within PRED_TOL + PRED_REL * |predictor step| of the predictor.
PRED_TOL = 0.03
PRED_REL = 0.25
#: Arc-length step (joint-space norm, rad): first, smallest, largest; steps per fold passage.
ARC_H0 = 0.15
ARC_HMIN = 1e-4
ARC_HMAX = 0.3
ARC_STEPS = 400
#: A flip guess this close (rad, every joint) to a walked sample at its arm angle is not polished.
FLIP_NEAR = 0.3
#: At most MAX_WALKED * n samples are walked and MAX_FLIP_SEEDS * n flips seeded per pose (about 4 n walked
#: on random poses): on an exact continuum (q2 = q6 = 0) every flip lands on another of its points.
MAX_WALKED = 16
MAX_FLIP_SEEDS = 2
#: Two samples at one arm angle closer than this in every joint (rad, modulo 2 pi) are the same.
SAME = 1e-6


@numba.njit(**_JIT, inline="always")
def _wrap(x):  # type: ignore[no-untyped-def]
    return (x + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(**_JIT)
def _aug(arm, Tf, psi, q, F, A, zs, os):  # type: ignore[no-untyped-def]
    _chain.augmented(arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm), arm_er(arm),
                     Tf, psi, q, F, A, zs, os)


@numba.njit(**_JIT)
def _newton(arm, Tf, psi, q, iters, ws):  # type: ignore[no-untyped-def]
    """Newton at arm angle psi from q (in place); returns the final max |residual|. On convergence ws's
    A holds the augmented Jacobian at q (the last evaluation is not followed by a solve)."""
    A, F, dq, zs, os, B, x, evals = ws
    err = 1e300
    for it in range(iters + 1):
        _aug(arm, Tf, psi, q, F, A, zs, os)
        evals[0] += 1
        err = 0.0
        for i in range(7):
            err = max(err, abs(F[i]))
        if err < STOP or it == iters or not math.isfinite(err) or (it >= 3 and err > 1e-3):
            break
        for i in range(7):
            for j in range(7):
                B[i, j] = A[i, j]
        if not _chain.solve7(B, F, dq):
            return 1e300
        n = 0.0
        for i in range(7):
            n = max(n, abs(dq[i]))
        f = 1.0 if n <= 0.5 else 0.5 / n
        for i in range(7):
            q[i] -= f * dq[i]
        if n < TINY and err < 1e-6:
            # quadratic convergence: the residual after a step this small is far below STOP (A stays
            # the Jacobian 1e-8 rad away, which is all the tangent predictor needs)
            return 0.0
    return err


@numba.njit(**_JIT)
def _tangent(A, row6, ws, t):  # type: ignore[no-untyped-def]
    """Solve [A rows 0-5; row6] t = e_7 into t; False where singular."""
    B, F = ws[5], ws[1]
    for i in range(6):
        for j in range(7):
            B[i, j] = A[i, j]
        F[i] = 0.0
    for j in range(7):
        B[6, j] = row6[j]
    F[6] = 1.0
    return _chain.solve7(B, F, t)


@numba.njit(**_JIT, inline="always")
def _normalize(src, dst):  # type: ignore[no-untyped-def]
    """dst = src / |src| for (7,) vectors (src and dst may be the same array)."""
    nt = 0.0
    for i in range(7):
        nt += src[i] * src[i]
    nt = math.sqrt(nt)
    for i in range(7):
        dst[i] = src[i] / nt


@numba.njit(**_JIT)
def workspace():  # type: ignore[no-untyped-def]
    """A, F, dq (Newton), zs, os (the chain), B (a copy for factoring), x (7,), and a count of the
    evaluations of the augmented system (1,)."""
    return (np.empty((7, 7)), np.empty(7), np.empty(7), np.empty((7, 3)), np.empty((7, 3)), np.empty((7, 7)),
            np.empty(7), np.zeros(1, dtype=np.int64))


@numba.njit(**_JIT)
def _arc(arm, Tf, psis, q, k, d, orient, ws, out_q):  # type: ignore[no-untyped-def]
    """Pseudo-arclength continuation from q (a solution at psis[k]) in the joint-space direction
    ``orient`` until the arm angle crosses psis[k + d] (returns d) or comes back across psis[k] (the
    fold's partner: returns -d). The sample there, polished at its arm angle, goes into out_q;
    returns 0 where the continuation fails."""
    A, F, dq, zs, os, B, x, evals = ws
    n = psis.shape[0]
    dpsi = 2.0 * math.pi / n
    psi_k = psis[k]
    t = np.empty(7)
    qa = q.copy()
    qc = np.empty(7)
    qp = np.empty(7)
    # tangent at q: the null vector of the pose Jacobian, oriented along ``orient``
    _aug(arm, Tf, psi_k, qa, F, A, zs, os)
    if not _tangent(A, orient, ws, t):
        return 0
    _normalize(t, t)
    ra = 0.0  # d * (psi - psi_k) at qa
    h = ARC_H0
    for _ in range(ARC_STEPS):
        for i in range(7):
            qp[i] = qa[i] + h * t[i]
            qc[i] = qp[i]
        ok = False
        rel = 0.0
        for it in range(8):
            _aug(arm, Tf, psi_k, qc, F, A, zs, os)
            evals[0] += 1
            rel = F[6]
            err = 0.0
            for i in range(6):
                err = max(err, abs(F[i]))
            c = 0.0
            for i in range(7):
                c += t[i] * (qc[i] - qp[i])
            if err < STOP and abs(c) < 1e-12:
                ok = True
                break
            if not math.isfinite(err) or (it >= 3 and err > 1e-3):
                break
            for i in range(7):
                A[6, i] = t[i]
            F[6] = c
            if not _chain.solve7(A, F, dq):
                break
            for i in range(7):
                qc[i] -= dq[i]
        moved = 0.0
        for i in range(7):
            moved = max(moved, abs(qc[i] - qa[i]))
        if not ok or moved > 2.0 * h:
            h *= 0.5
            if h < ARC_HMIN:
                return 0
            continue
        rc = d * rel
        target = -1.0
        newd = 0
        if rc >= dpsi:
            target, newd = dpsi, d
        elif rc < 0.0:
            target, newd = 0.0, -d
        if newd != 0:
            f = (target - ra) / (rc - ra)
            for i in range(7):
                out_q[i] = qa[i] + f * (qc[i] - qa[i])
            kn = (k + d) % n if newd == d else k
            err = _newton(arm, Tf, psis[kn], out_q, 10, ws)
            if not err < STOP * 50:
                return 0
            dist = 0.0
            for i in range(7):
                dist = max(dist, abs(out_q[i] - qa[i]), abs(out_q[i] - qc[i]))
            if dist > 4.0 * h + 1e-3:
                return 0
            return newd
        # next tangent: [J(qc); t] t' = e_7 (rows 0-5 of A are J at qc: no solve followed the last evaluation)
        if not _tangent(A, t, ws, x):
            return 0
        _normalize(x, t)
        for i in range(7):
            qa[i] = qc[i]
        ra = rc
        if it <= 2:
            h = min(h * 1.5, ARC_HMAX)
    return 0


@numba.njit(**_JIT)
def _inside_some_turn(q, lower, upper):  # type: ignore[no-untyped-def]
    """Whether q, each joint moved by some whole number of turns, lies inside the limits."""
    for j in range(7):
        m = math.ceil((lower[j] - 1e-9 - q[j]) / (2.0 * math.pi))
        if q[j] + 2.0 * math.pi * m > upper[j] + 1e-9:
            return False
    return True


@numba.njit(**_JIT)
def _find(rq, nxt, head, k, q, tol=SAME):  # type: ignore[no-untyped-def]
    """A walked sample at arm angle k within tol (rad, modulo 2 pi) of q in every joint, or -1."""
    i = head[k]
    while i >= 0:
        same = True
        for j in range(7):
            dj = rq[i, j] - q[j]
            if abs(dj - 2.0 * math.pi * math.floor(dj / (2.0 * math.pi) + 0.5)) > tol:
                same = False
                break
        if same:
            return i
        i = nxt[i]
    return -1


@numba.njit(**_JIT)
def trace(arm, Tf, psis, seeds_in, seed_k_in, outside, max_step, budget, flip_points, stats):  # type: ignore[no-untyped-def]
    """Walk the self-motion of flange pose Tf (4, 4) from each seed (K, 7), a solution at psis[seed_k].

    Returns (q (M, 7) unwrapped, k (M,), seg (M,), seq (M,)) of every sample walked, up to ``outside``
    consecutive ones outside the limits; ``budget``: most samples per seed and direction; flip_points:
    walked samples per seed whose flips are tried. stats (8,) counts psi steps taken, psi steps refused,
    arc-length passages that found a sample, those that failed, the evaluations of the augmented system,
    and of those the psi steps', the arcs' and the flips'."""
    n = psis.shape[0]
    dpsi = 2.0 * math.pi / n
    lower, upper = arm_lower(arm), arm_upper(arm)
    cap = 16 * n + seeds_in.shape[0]
    rq = np.empty((cap, 7))
    rk = np.empty(cap, dtype=np.int64)
    rseg = np.empty(cap, dtype=np.int64)
    rseq = np.empty(cap, dtype=np.int64)
    nxt = np.empty(cap, dtype=np.int64)
    head = np.full(n, -1, dtype=np.int64)
    m = 0
    nseg = 0
    ws = workspace()
    A, F, dq, zs, os, B, x, evals = ws
    q = np.empty(7)
    qn = np.empty(7)
    qp = np.empty(7)
    orient = np.empty(7)
    xprev = np.zeros(7)
    # the seed queue: the given seeds, then the flips of walked samples
    ns = seeds_in.shape[0]
    seeds = np.empty((max(ns, 1) + 64, 7))
    seed_k = np.empty(max(ns, 1) + 64, dtype=np.int64)
    seeds[:ns] = seeds_in
    seed_k[:ns] = seed_k_in
    g = np.empty(7)
    s = -1
    while s + 1 < ns and m < MAX_WALKED * n:
        s += 1
        k0 = seed_k[s]
        if _find(rq, nxt, head, k0, seeds[s]) >= 0:
            continue
        m_first = m
        base = nseg
        nseg += 1
        for d in (1, -1):
            for i in range(7):
                q[i] = seeds[s, i]
            k = k0
            seq = 0
            cur = base
            if d == 1:
                if m == cap:  # grow the records
                    cap *= 2
                    rq = np.vstack((rq, np.empty_like(rq)))
                    rk = np.concatenate((rk, np.empty_like(rk)))
                    rseg = np.concatenate((rseg, np.empty_like(rseg)))
                    rseq = np.concatenate((rseq, np.empty_like(rseq)))
                    nxt = np.concatenate((nxt, np.empty_like(nxt)))
                rq[m] = q
                rk[m], rseg[m], rseq[m] = k, cur, 0
                nxt[m] = head[k]
                head[k] = m
                m += 1
            step = d
            err = _newton(arm, Tf, psis[k], q, 6, ws)  # A at the seed
            have_a = err < STOP * 50
            smooth = False
            out_run = 0
            for _ in range(budget):
                if m >= MAX_WALKED * n:
                    break
                took = False
                if have_a and _tangent(A, A[6], ws, x):  # dq/dpsi
                    big = 0.0
                    for i in range(7):
                        big = max(big, abs(dpsi * x[i]))
                    if big <= PRED_MAX:
                        for i in range(7):
                            # second order from the previous sample's tangent where there is one
                            curve = 0.5 * (x[i] - xprev[i]) if smooth else 0.0
                            qp[i] = q[i] + step * dpsi * (x[i] + curve)
                            qn[i] = qp[i]
                        kn = (k + step) % n
                        e0 = evals[0]
                        err = _newton(arm, Tf, psis[kn], qn, 8, ws)
                        stats[5] += evals[0] - e0
                        off = 0.0
                        moved = 0.0
                        for i in range(7):
                            off = max(off, abs(qn[i] - qp[i]))
                            moved = max(moved, abs(qn[i] - q[i]))
                        if err < STOP * 50 and off <= PRED_TOL + PRED_REL * big and moved <= max_step:
                            took = True
                            smooth = True
                            stats[0] += 1
                            for i in range(7):
                                orient[i] = step * x[i]
                                xprev[i] = x[i]
                            k = kn
                            seq += d
                        else:
                            _aug(arm, Tf, psis[k], q, F, A, zs, os)  # A back at q for the arc step
                if not took:
                    smooth = False
                    stats[1] += 1
                    # arc length from q, along the direction of travel
                    if have_a and _tangent(A, A[6], ws, x):
                        for i in range(7):
                            orient[i] = step * x[i]
                    elif seq == 0:
                        break
                    e0 = evals[0]
                    r = _arc(arm, Tf, psis, q, k, step, orient, ws, qn)
                    stats[6] += evals[0] - e0
                    if r == 0:
                        stats[3] += 1
                        break
                    stats[2] += 1
                    jump = 0.0
                    for i in range(7):
                        jump = max(jump, abs(qn[i] - q[i]))
                    if r != step or jump > max_step:
                        # a fold (the partner at the same arm angle, a new stretch the other way), or a
                        # whirl past a near-singularity faster than max_step per sample: a new branch
                        cur = nseg
                        nseg += 1
                    if r != step:
                        step = r
                    else:
                        k = (k + step) % n
                    seq += d  # (_arc's last Newton left A at the new sample)
                    for i in range(7):
                        orient[i] = qn[i] - q[i]
                if _inside_some_turn(qn, lower, upper):
                    out_run = 0
                else:
                    out_run += 1
                    if out_run > outside:
                        break
                if _find(rq, nxt, head, k, qn) >= 0:  # closed, or joined a walked stretch
                    break
                for i in range(7):
                    q[i] = qn[i]
                have_a = True
                if m == cap:
                    cap *= 2
                    rq = np.vstack((rq, np.empty_like(rq)))
                    rk = np.concatenate((rk, np.empty_like(rk)))
                    rseg = np.concatenate((rseg, np.empty_like(rseg)))
                    rseq = np.concatenate((rseq, np.empty_like(rseq)))
                    nxt = np.concatenate((nxt, np.empty_like(nxt)))
                rq[m] = q
                rk[m], rseg[m], rseq[m] = k, cur, seq
                nxt[m] = head[k]
                head[k] = m
                m += 1
        # flips of a few walked samples at their arm angle: shoulder (q1 + pi, -q2, q3 + pi), wrist
        # (q5 + pi, -q6, q7 + pi) and both. For intersecting axes they are exact solutions; YuMi's
        # are offset, and Newton from them lands on another curve of the self-motion more often than not
        walked = m - m_first
        if flip_points > 0 and walked > 0:
            stride = max(1, walked // flip_points)
            for i in range(m_first, m, stride):
                if not _inside_some_turn(rq[i], lower, upper):
                    continue
                for f in range(3):
                    for j in range(7):
                        g[j] = rq[i, j]
                    if f != 1:
                        g[0] += math.pi
                        g[1] = -g[1]
                        g[2] += math.pi
                    if f != 0:
                        g[4] += math.pi
                        g[5] = -g[5]
                        g[6] += math.pi
                    if not (lower[1] - 0.2 <= g[1] <= upper[1] + 0.2 and lower[5] - 0.2 <= g[5] <= upper[5] + 0.2):
                        continue
                    if _find(rq, nxt, head, rk[i], g, FLIP_NEAR) >= 0:
                        continue  # Newton would most likely land on that walked sample
                    e0 = evals[0]
                    err = _newton(arm, Tf, psis[rk[i]], g, 8, ws)
                    stats[7] += evals[0] - e0
                    if not (err < STOP * 50 and _inside_some_turn(g, lower, upper)):
                        continue
                    if _find(rq, nxt, head, rk[i], g) >= 0:
                        continue
                    if ns - seeds_in.shape[0] >= MAX_FLIP_SEEDS * n:
                        continue
                    if ns == seeds.shape[0]:
                        seeds = np.vstack((seeds, np.empty_like(seeds)))
                        seed_k = np.concatenate((seed_k, np.empty_like(seed_k)))
                    seeds[ns] = g
                    seed_k[ns] = rk[i]
                    ns += 1
    stats[4] += evals[0]
    return rq[:m].copy(), rk[:m].copy(), rseg[:m].copy(), rseq[:m].copy()


@numba.njit(**_JIT)
def assemble(arm, rq, rk, rseg, rseq, n):  # type: ignore[no-untyped-def]
    """The in-limit solutions of the walked samples: every whole-turn variant inside the limits, with
    its branch (one per stretch, variant and unbroken run; numbered from 0 in order of appearance).
    Returns (q (M, 7), k (M,), branch (M,)) sorted by branch, then by arm-angle index k (< n)."""
    lower, upper = arm_lower(arm), arm_upper(arm)
    M = rq.shape[0]
    key = np.empty(M, dtype=np.int64)
    big = 4 * M + 8
    for i in range(M):
        key[i] = rseg[i] * big + rseq[i] + 2 * M + 4
    order = np.argsort(key, kind="mergesort")
    cap = 4 * M + 4
    oq = np.empty((cap, 7))
    ok = np.empty(cap, dtype=np.int64)
    ob = np.empty(cap, dtype=np.int64)
    lo = np.empty(7, dtype=np.int64)
    hi = np.empty(7, dtype=np.int64)
    codes = np.empty(64, dtype=np.int64)
    cbranch = np.empty(64, dtype=np.int64)
    clast = np.empty(64, dtype=np.int64)
    nc = 0
    out = 0
    nb = 0
    prev_seg = -1
    for r in range(M):
        i = order[r]
        if rseg[i] != prev_seg:
            nc = 0
            prev_seg = rseg[i]
        count = 1
        for j in range(7):
            lo[j] = math.ceil((lower[j] - 1e-9 - rq[i, j]) / (2.0 * math.pi))
            hi[j] = math.floor((upper[j] + 1e-9 - rq[i, j]) / (2.0 * math.pi))
            count *= max(0, hi[j] - lo[j] + 1)
        for v in range(count):
            c = v
            code = 0
            if out == cap:
                cap *= 2
                oq = np.vstack((oq, np.empty_like(oq)))
                ok = np.concatenate((ok, np.empty_like(ok)))
                ob = np.concatenate((ob, np.empty_like(ob)))
            for j in range(7):
                w = hi[j] - lo[j] + 1
                mj = lo[j] + c % w
                c //= w
                oq[out, j] = rq[i, j] + 2.0 * math.pi * mj
                code = code * 16 + (mj + 8)
            b = -1
            for t in range(nc):
                if codes[t] == code:
                    if clast[t] == rseq[i] - 1 or clast[t] == rseq[i] + 1:
                        b = cbranch[t]
                        clast[t] = rseq[i]
                    else:
                        codes[t] = -1
                    break
            if b < 0:
                b = nb
                nb += 1
                if nc < 64:
                    codes[nc], cbranch[nc], clast[nc] = code, b, rseq[i]
                    nc += 1
            ok[out] = rk[i]
            ob[out] = b
            out += 1
    key = np.empty(out, dtype=np.int64)
    for i in range(out):
        key[i] = ob[i] * n + ok[i]
    order = np.argsort(key, kind="mergesort")
    return oq[order].copy(), ok[order].copy(), ob[order].copy()


@numba.njit(**_JIT)
def probe(arm, free, Tf, psis, starts, iters, margin):  # type: ignore[no-untyped-def]
    """Seeds for the walk without a complete solve: damped least squares on the pose alone from each
    of starts (S, 7) (clamped to the limits), then Newton at the nearest sampled arm angle. Returns
    (q (m, 7), k (m,)) of those that converged within ``margin`` (rad) of the limits (up to whole turns).
    ``free``: the arm packed with wider limits, for the local solve (unclamped where they are wide)."""
    n = psis.shape[0]
    lower, upper = arm_lower(arm), arm_upper(arm)
    J = np.empty((6, 7))
    R = np.empty((3, 3))
    p = np.empty(3)
    e = np.empty(7)
    y = np.empty(6)
    ws = workspace()
    out = np.empty((starts.shape[0], 7))
    ks = np.empty(starts.shape[0], dtype=np.int64)
    m = 0
    for s in range(starts.shape[0]):
        q = starts[s].copy()
        # only to 1e-6: Newton at the arm angle polishes it (giving up on starts still 0.05 off after
        # half the iterations lost 3 % of the samples on one arm: not kept)
        err = _dls(free, Tf, q, iters, 0.6, J, R, p, ws[0], e, y, 1e-6)[0]
        if not err < 1e-6:
            continue
        _aug(arm, Tf, 0.0, q, ws[1], ws[0], ws[3], ws[4])
        psi = ws[1][6]  # psi(q) - 0
        k = int(math.floor((psi + math.pi) / (2.0 * math.pi) * n + 0.5)) % n
        err = _newton(arm, Tf, psis[k], q, 10, ws)
        if err < STOP * 50 and _inside_some_turn(q, lower - margin, upper + margin):
            out[m] = q
            ks[m] = k
            m += 1
    return out[:m].copy(), ks[:m].copy()
