"""Numba kernels for the surface simulation (advection on the unit-disc grid).

Grid convention (both fine and coarse grids): array ``q[i, j]`` is the cell centred at
normalised coordinates ``xi_x = -1 + (j + 0.5) * 2 / n``, ``xi_y = -1 + (i + 0.5) * 2 / n``;
the liquid surface is the unit disc ``xi_x^2 + xi_y^2 < 1``.  Velocities passed to the
advection kernels are on the same grid as the fields, already scaled by the caller to
*cells per time step*, so the kernels need not know the physical metric.

Threads and determinism: the kernels run in parallel (numba ``prange``) only over
independent outputs: a row of a per-cell map, or one whole field of the cloud-in-cell
scatter (whose additions into neighbouring cells would race between rows).  Every output
value is computed by one thread in the serial order, so results are bit-identical for any
thread count (``numba.set_num_threads``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always", fastmath=True)
def _bilinear(q: np.ndarray, y: float, x: float) -> float:
    """Bilinear sample of 2-D ``q`` at fractional index (y, x), clamped to the array."""
    n0, n1 = q.shape
    y = min(max(y, 0.0), n0 - 1.0)
    x = min(max(x, 0.0), n1 - 1.0)
    i0 = min(int(y), n0 - 2)
    j0 = min(int(x), n1 - 2)
    fy = y - i0
    fx = x - j0
    return (1 - fy) * ((1 - fx) * q[i0, j0] + fx * q[i0, j0 + 1]) + fy * (
        (1 - fx) * q[i0 + 1, j0] + fx * q[i0 + 1, j0 + 1]
    )


@nb.njit(cache=True, inline="always", fastmath=True)
def _clamp_disc(yi: float, xj: float, n: int, rmax: float) -> tuple[float, float]:
    """Pull a fractional index position back inside the disc of normalised radius ``rmax``."""
    h = 2.0 / n
    ex = -1.0 + (xj + 0.5) * h
    ey = -1.0 + (yi + 0.5) * h
    r2 = ex * ex + ey * ey
    if r2 > rmax * rmax:
        s = rmax / math.sqrt(r2)
        xj = (ex * s + 1.0) / h - 0.5
        yi = (ey * s + 1.0) / h - 0.5
    return yi, xj


@nb.njit(cache=True, fastmath=True, parallel=True)
def departure(u: np.ndarray, v: np.ndarray, sign: float, mask: np.ndarray, rmax_cells: float,
              py: np.ndarray, px: np.ndarray) -> None:
    """RK2 (midpoint) trajectory end points over one step, as fractional indices.

    ``u, v`` in cells per step on the field grid; ``sign`` = +1 for forward (destination),
    -1 for backward (departure).  End points are pulled back inside the disc (the wall),
    ``rmax_cells`` cells inside its edge.
    """
    n = u.shape[0]
    rmax = 1.0 - rmax_cells * 2.0 / n
    for i in nb.prange(n):
        for j in range(n):
            if not mask[i, j]:
                py[i, j] = i
                px[i, j] = j
                continue
            dx = sign * u[i, j]
            dy = sign * v[i, j]
            my = i + 0.5 * dy
            mx = j + 0.5 * dx
            dx = sign * _bilinear(u, my, mx)
            dy = sign * _bilinear(v, my, mx)
            yi, xj = _clamp_disc(i + dy, j + dx, n, rmax)
            py[i, j] = yi
            px[i, j] = xj


@nb.njit(cache=True, fastmath=True, inline="always")
def _scatter_one(q: np.ndarray, yi_a: np.ndarray, xj_a: np.ndarray, mask: np.ndarray, out: np.ndarray) -> None:
    n = q.shape[0]
    out[:] = 0.0
    for i in range(n):
        for j in range(n):
            if not mask[i, j]:
                continue
            v = q[i, j]
            yi = yi_a[i, j]
            xj = xj_a[i, j]
            i0 = int(math.floor(yi))
            j0 = int(math.floor(xj))
            if i0 < 0 or j0 < 0 or i0 + 1 >= n or j0 + 1 >= n:
                out[i, j] += v
                continue
            fy = yi - i0
            fx = xj - j0
            w00 = (1 - fy) * (1 - fx) if mask[i0, j0] else 0.0
            w01 = (1 - fy) * fx if mask[i0, j0 + 1] else 0.0
            w10 = fy * (1 - fx) if mask[i0 + 1, j0] else 0.0
            w11 = fy * fx if mask[i0 + 1, j0 + 1] else 0.0
            ws = w00 + w01 + w10 + w11
            if ws <= 1e-12:
                out[i, j] += v
                continue
            v = v / ws
            out[i0, j0] += w00 * v
            out[i0, j0 + 1] += w01 * v
            out[i0 + 1, j0] += w10 * v
            out[i0 + 1, j0 + 1] += w11 * v


@nb.njit(cache=True, fastmath=True, parallel=True)
def scatter(fields: np.ndarray, py: np.ndarray, px: np.ndarray, idx: np.ndarray, which: np.ndarray,
            mask: np.ndarray, out: np.ndarray) -> None:
    """Mass-conserving forward semi-Lagrangian (cloud-in-cell) remap of ``fields`` (k, n, n).

    Only the fields ``idx`` are moved (the others in ``out`` are left as they are); field
    ``idx[s]`` goes with the positions ``py[which[s]], px[which[s]]`` (``py, px``: (p, n, n)).
    Each cell's content goes to its destination split bilinearly among the four
    surrounding cells that lie inside the disc (weights renormalised), so the total of
    every field is conserved to round-off.  Fields run in parallel, each by one thread.
    """
    for s in nb.prange(idx.size):
        f = idx[s]
        w = which[s]
        _scatter_one(fields[f], py[w], px[w], mask, out[f])


@nb.njit(cache=True, fastmath=True, parallel=True)
def gather(fields: np.ndarray, py: np.ndarray, px: np.ndarray, mask: np.ndarray, out: np.ndarray) -> None:
    """Backward semi-Lagrangian step (Stam 1999): each cell takes the bilinear value at its
    departure point (``py, px``); unconditionally stable.  Cells outside the disc keep
    their value."""
    k, n, _ = fields.shape
    for i in nb.prange(n):
        for j in range(n):
            if not mask[i, j]:
                for f in range(k):
                    out[f, i, j] = fields[f, i, j]
                continue
            for f in range(k):
                out[f, i, j] = _bilinear(fields[f], py[i, j], px[i, j])


@nb.njit(cache=True, fastmath=True, parallel=True)
def smooth(a: np.ndarray, mask: np.ndarray, coef: float, out: np.ndarray) -> None:
    """Conservative 5-point diffusion step inside the disc: ``coef`` = D dt / h^2 (<= 0.25).

    Only faces between two inside cells carry flux, so the wall is no-flux and the total
    is conserved exactly.
    """
    n = a.shape[0]
    for i in nb.prange(n):
        for j in range(n):
            if not mask[i, j]:
                out[i, j] = a[i, j]
                continue
            c = a[i, j]
            acc = 0.0
            if i > 0 and mask[i - 1, j]:
                acc += a[i - 1, j] - c
            if i < n - 1 and mask[i + 1, j]:
                acc += a[i + 1, j] - c
            if j > 0 and mask[i, j - 1]:
                acc += a[i, j - 1] - c
            if j < n - 1 and mask[i, j + 1]:
                acc += a[i, j + 1] - c
            out[i, j] = c + coef * acc


@nb.njit(cache=True, fastmath=True, parallel=True)
def positions_from_coarse(du: np.ndarray, dv: np.ndarray, ratio_out: float, mask: np.ndarray,
                          rmax_cells: float, py: np.ndarray, px: np.ndarray) -> None:
    """Fine-grid trajectory end points from a coarse (m, m) displacement field.

    ``du, dv`` are displacements in *coarse* cells (from :func:`departure` run on the
    coarse grid, minus the start index); they are interpolated bilinearly to each fine
    cell and scaled by ``ratio_out = n / m``.  End points are pulled back into the disc.
    """
    n = mask.shape[0]
    m = du.shape[0]
    ratio = m / n
    rmax = 1.0 - rmax_cells * 2.0 / n
    for i in nb.prange(n):
        ci = (i + 0.5) * ratio - 0.5
        for j in range(n):
            if not mask[i, j]:
                py[i, j] = i
                px[i, j] = j
                continue
            cj = (j + 0.5) * ratio - 0.5
            dx = ratio_out * _bilinear(du, ci, cj)
            dy = ratio_out * _bilinear(dv, ci, cj)
            yi, xj = _clamp_disc(i + dy, j + dx, n, rmax)
            py[i, j] = yi
            px[i, j] = xj


@nb.njit(cache=True, fastmath=True, parallel=True)
def foam_push(phi: np.ndarray, hx: float, hy: float, yield_head: float, mobility: float,
              weight: np.ndarray, up: np.ndarray) -> None:
    """Foam spreading velocity ``-mobility * grad(phi)`` shrunk by the yield (Bingham).

    ``phi`` (m^2) is the smoothed ``h^2/2`` on the coarse grid; where ``|grad phi|`` is below
    ``yield_head`` (m) the foam does not move.  Central differences with even reflection
    at the grid edge; ``weight`` is the wall (Brinkman) factor.  Writes ``up`` (2, m, m).
    """
    m = phi.shape[0]
    for i in nb.prange(m):
        im = max(i - 1, 0)
        ip = min(i + 1, m - 1)
        for j in range(m):
            jm = max(j - 1, 0)
            jp = min(j + 1, m - 1)
            gx = (phi[i, jp] - phi[i, jm]) / (2.0 * hx)
            gy = (phi[ip, j] - phi[im, j]) / (2.0 * hy)
            mag = math.sqrt(gx * gx + gy * gy)
            if mag <= yield_head:
                up[0, i, j] = 0.0
                up[1, i, j] = 0.0
                continue
            s = -(1.0 - yield_head / mag) * mobility * weight[i, j]
            up[0, i, j] = gx * s
            up[1, i, j] = gy * s


@nb.njit(cache=True, fastmath=True, parallel=True)
def coarsen(fine: np.ndarray, idx: np.ndarray, out: np.ndarray) -> None:
    """2 x 2 block means of the fields ``idx`` of ``fine`` (k, 2m, 2m) into ``out`` (>= k, m, m)."""
    m = out.shape[1]
    for i in nb.prange(m):
        for f in idx:
            for j in range(m):
                out[f, i, j] = 0.25 * ((fine[f, 2 * i, 2 * j] + fine[f, 2 * i, 2 * j + 1])
                                       + (fine[f, 2 * i + 1, 2 * j] + fine[f, 2 * i + 1, 2 * j + 1]))
