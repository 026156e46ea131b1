"""Compiled inner loops of the CEKF step (numba): the prediction, the bounds and the measurement update.

Why compiled: one step's algebra is ~1.5 MFLOP on the 93-element state, and written with numpy it is
~50 small calls whose Python overhead (1–3 µs each) costs more than the arithmetic itself. Here each
stage is one call. The matrix products go to BLAS (numba's np.dot, or scipy's dgemm bound by symbol
where it reads row blocks of P in place); written out by hand are the structured F P Fᵀ, the loops over
the bounds, and the 45 × 45 Cholesky factor and forward substitution, which at this size are call and
blocking overhead more than arithmetic in LAPACK's dpotrf and BLAS's dtrsm (docs/filter.md, "Speed").
The numpy formulation they replace is the reference in the tests.

Compiled once per machine and cached next to this file (numba's cache=True); the first CEKF of a
fresh installation pays a few seconds of compilation. The kernels keep the GIL (no nogil): they last
5–50 µs, and a thread that lets go of the GIL for that long waits up to the switch interval to get it
back when another thread runs Python — in the live service that cost more than the overlap gained.
"""

from __future__ import annotations

from typing import Any

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import get_cython_function_address, intrinsic

# Status codes of `update`.
UPDATE_OK = 0
UPDATE_NOT_POSITIVE_DEFINITE = 1
UPDATE_NOT_FINITE = 2


# BLAS calls that numba has no np.* for: scipy's own BLAS (the one numba's np.dot uses), bound by a
# symbol name, so that the compiled kernels stay cacheable (a raw address would change every run).
_F64, _I32, _CHAR = types.CPointer(types.float64), types.CPointer(types.int32), types.CPointer(types.int8)


def _blas(name: str, signature: Any, library: str = "cython_blas") -> Any:
    """scipy's `name` (scipy.linalg.cython_blas or cython_lapack) as a function compiled kernels call
    (callable from numba code only: Fortran conventions, every argument a pointer)."""
    symbol = f"kinescore_scipy_{name}"
    llvm.add_symbol(symbol, get_cython_function_address(f"scipy.linalg.{library}", name))
    return types.ExternalFunction(symbol, signature)


@njit(cache=True, fastmath={"contract"})
def cholesky_upper(s: np.ndarray) -> bool:
    """In place: the upper triangle of the symmetric `s` (n, n), C order, becomes Lᵀ, L the lower
    Cholesky factor (S = L Lᵀ); the lower triangle is left as it was. False if S is not positive
    definite (a pivot not > 0, NaN included).

    Row k of Lᵀ is S's row k less Σ_{i<k} Lᵀ[i, k] Lᵀ[i, k:], four rows i at a time, then scaled by its
    pivot: every inner loop runs along contiguous rows (vectorised, FMA). At 45 × 45 this is ~3.5 µs
    against LAPACK dpotrf's ~5.3, whose call and blocking cost more than its 15 k multiply-adds.
    """
    m = s.shape[0]
    for k in range(m):
        row = s[k, k:]
        n = m - k
        i = 0
        while i + 4 <= k:
            f0, f1, f2, f3 = s[i, k], s[i + 1, k], s[i + 2, k], s[i + 3, k]
            r0, r1, r2, r3 = s[i, k:], s[i + 1, k:], s[i + 2, k:], s[i + 3, k:]
            for j in range(n):
                row[j] -= f0 * r0[j] + f1 * r1[j] + f2 * r2[j] + f3 * r3[j]
            i += 4
        while i < k:
            f, r = s[i, k], s[i, k:]
            for j in range(n):
                row[j] -= f * r[j]
            i += 1
        pivot = row[0]
        if not pivot > 0.0:
            return False
        pivot = np.sqrt(pivot)
        scale = 1.0 / pivot
        for j in range(n):
            row[j] *= scale
        row[0] = pivot
    return True


@njit(cache=True, fastmath={"contract"})
def solve_lower(chol: np.ndarray, b: np.ndarray) -> None:
    """In place: B ← L⁻¹ B, Lᵀ = the upper triangle of `chol` (m, m) (`cholesky_upper`), B (m, n);
    both C order.

    Forward substitution by rows: B[i] ← (B[i] − Σ_{k<i} L[i, k] B[k]) / L[i, i], L[i, k] = chol[k, i],
    four rows k at a time along B's contiguous rows. At 45 × 40 ~4 µs against BLAS dtrsm's ~5.5.
    """
    m, n = b.shape
    for i in range(m):
        row = b[i]
        k = 0
        while k + 4 <= i:
            f0, f1, f2, f3 = chol[k, i], chol[k + 1, i], chol[k + 2, i], chol[k + 3, i]
            b0, b1, b2, b3 = b[k], b[k + 1], b[k + 2], b[k + 3]
            for j in range(n):
                row[j] -= f0 * b0[j] + f1 * b1[j] + f2 * b2[j] + f3 * b3[j]
            k += 4
        while k < i:
            f, r = chol[k, i], b[k]
            for j in range(n):
                row[j] -= f * r[j]
            k += 1
        scale = 1.0 / chol[i, i]
        for j in range(n):
            row[j] *= scale


# dgemm(transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc): C ← α op(A) op(B) + β C (column-major).
_dgemm = _blas("dgemm", types.void(_CHAR, _CHAR, _I32, _I32, _I32, _F64, _F64, _I32, _F64, _I32, _F64, _F64, _I32))


@njit(cache=True)
def multiply(
    rows: int,
    columns: int,
    inner: int,
    alpha: float,
    a: np.ndarray,
    a_stride: int,
    a_transposed: bool,
    b: np.ndarray,
    b_stride: int,
    b_transposed: bool,
    beta: float,
    c: np.ndarray,
    c_stride: int,
) -> None:
    """C ← α op(A) op(B) + β C in C order (BLAS dgemm) on blocks given by their first element and row
    stride, so that blocks of a matrix are read and written in place: op(A) (rows, inner) is A, or Aᵀ
    with `a_transposed`, A stored from `a` (a 1-D view starting at its first element) with rows
    `a_stride` apart; B likewise (op(B): inner × columns); C (rows, columns) in `c`, rows `c_stride` apart.

    Read column-major, a C-order block is its transpose: Cᵀ = op(B)ᵀ op(A)ᵀ, a stored block transposed
    exactly when its op is not.
    """
    flags = np.array([ord("T") if b_transposed else ord("N"), ord("T") if a_transposed else ord("N")], np.int8)
    sizes = np.array([columns, rows, inner, b_stride, a_stride, c_stride], np.int32)
    scalars = np.array([alpha, beta])
    _dgemm(
        flags[0:].ctypes,
        flags[1:].ctypes,
        sizes[0:].ctypes,
        sizes[1:].ctypes,
        sizes[2:].ctypes,
        scalars[0:].ctypes,
        b.ctypes,
        sizes[3:].ctypes,
        a.ctypes,
        sizes[4:].ctypes,
        scalars[1:].ctypes,
        c.ctypes,
        sizes[5:].ctypes,
    )


def _prefetch_typing(typingctx: Any, address: Any) -> Any:
    """A hint to the CPU to bring the cache line at the integer `address` into its caches (LLVM's
    prefetch: read, high locality); no effect on any value."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        pointer = ir.IntType(8).as_pointer()
        hint = ir.FunctionType(ir.VoidType(), [pointer, ir.IntType(32), ir.IntType(32), ir.IntType(32)])
        function = cgutils.get_or_insert_function(builder.module, hint, "llvm.prefetch.p0")
        read, locality, data = (ir.Constant(ir.IntType(32), value) for value in (0, 3, 1))
        builder.call(function, [builder.inttoptr(args[0], pointer), read, locality, data])
        return context.get_dummy_value()

    return types.void(address), codegen


_prefetch: Any = intrinsic(_prefetch_typing)  # in compiled code: _prefetch(address)


@njit(cache=True)
def prefetch(a: np.ndarray) -> None:
    """Ask for every cache line of the C-contiguous `a` in address order, before it is read in a
    scattered order. A worker steps its sessions in turn, so each session's P (69 kB) comes back from
    memory at its step; the prediction walks it by 3 × 3 blocks and mirrors them, an order the hardware
    prefetcher does not follow, so without this each line is waited for in turn."""
    start = a.ctypes.data
    for offset in range(0, a.size * a.itemsize, 64):
        _prefetch(start + offset)


@njit(cache=True)
def predict(x: np.ndarray, p: np.ndarray, sigma2: np.ndarray, dt: float) -> None:
    """In place: X ← F X, P ← F P Fᵀ + Q (eq. 2, 3, 6) for X = [θ, θ̇, θ̈, L], n = sigma2.size.

    F = I + Δt blocks: on one coordinate's (θ, θ̇, θ̈) it is G = [[1, Δt, Δt²/2], [0, 1, Δt], [0, 0, 1]],
    on the lengths the identity. So P is predicted in one pass over its 3 × 3 blocks of two coordinates
    (G B Gᵀ, plus σ² g gᵀ on the diagonal blocks) and its coordinate–length columns (G v): each entry
    read and written once. Blocks below the diagonal are the mirror of those above, and a diagonal
    block is mirrored from its upper triangle, so the result is exactly symmetric.
    """
    prefetch(p)
    n, size = sigma2.size, x.size
    half = 0.5 * dt * dt
    for i in range(n):
        x[i] += dt * x[n + i] + half * x[2 * n + i]
        x[n + i] += dt * x[2 * n + i]
    g0, g1, g2 = dt**3 / 6.0, half, dt
    for a in range(n):
        a0, a1, a2 = a, n + a, 2 * n + a
        for b in range(a, n):
            b0, b1, b2 = b, n + b, 2 * n + b
            # G B, row by row (the θ̈ row is unchanged) ...
            r00 = p[a0, b0] + dt * p[a1, b0] + half * p[a2, b0]
            r01 = p[a0, b1] + dt * p[a1, b1] + half * p[a2, b1]
            r02 = p[a0, b2] + dt * p[a1, b2] + half * p[a2, b2]
            r10 = p[a1, b0] + dt * p[a2, b0]
            r11 = p[a1, b1] + dt * p[a2, b1]
            r12 = p[a1, b2] + dt * p[a2, b2]
            r20, r21, r22 = p[a2, b0], p[a2, b1], p[a2, b2]
            # ... then (G B) Gᵀ, column by column (the θ̈ column is unchanged).
            c00 = r00 + dt * r01 + half * r02
            c01 = r01 + dt * r02
            c10 = r10 + dt * r11 + half * r12
            c11 = r11 + dt * r12
            c20 = r20 + dt * r21 + half * r22
            c21 = r21 + dt * r22
            if a == b:
                q = sigma2[a]
                c00 += q * g0 * g0
                c01 += q * g0 * g1
                r02 += q * g0 * g2
                c11 += q * g1 * g1
                r12 += q * g1 * g2
                r22 += q * g2 * g2
                c10, c20, c21 = c01, r02, r12
            p[a0, b0], p[a0, b1], p[a0, b2] = c00, c01, r02
            p[a1, b0], p[a1, b1], p[a1, b2] = c10, c11, r12
            p[a2, b0], p[a2, b1], p[a2, b2] = c20, c21, r22
            if a != b:
                p[b0, a0], p[b1, a0], p[b2, a0] = c00, c01, r02
                p[b0, a1], p[b1, a1], p[b2, a1] = c10, c11, r12
                p[b0, a2], p[b1, a2], p[b2, a2] = c20, c21, r22
        for column in range(3 * n, size):  # the lengths: F v on the coordinate's rows, mirrored
            rate, acceleration = p[a1, column], p[a2, column]
            angle = p[a0, column] + dt * rate + half * acceleration
            rate += dt * acceleration
            p[a0, column], p[column, a0] = angle, angle
            p[a1, column], p[column, a1] = rate, rate


@njit(cache=True)
def measurement_variances(
    variance: np.ndarray,
    inferred: np.ndarray,
    contact: np.ndarray,
    inferred_factor: float,
    contact_variance: float,
    out: np.ndarray,
) -> np.ndarray:
    """`out` (3c,) ← R's diagonal: `variance` (3c,), times `inferred_factor` on an inferred centre's
    rows, `contact_variance` on those of an ankle measured at its foot's place (`contact`)."""
    for c in range(inferred.size):
        for axis in range(3):
            r = 3 * c + axis
            if contact[c]:
                out[r] = contact_variance
            elif inferred[c]:
                out[r] = variance[r] * inferred_factor
            else:
                out[r] = variance[r]
    return out


@njit(cache=True)
def measurement_masks(
    centres: np.ndarray,
    states: np.ndarray,
    not_tracked: int,
    inferred_state: int,
    usable: np.ndarray,
    inferred: np.ndarray,
) -> tuple[int, int]:
    """In place: usable[i] = centre i finite and tracked, inferred[i] = usable and INFERRED; returns both counts."""
    n_used = n_inferred = 0
    for i in range(centres.shape[0]):
        ok = states[i] != not_tracked
        for a in range(3):
            ok = ok and np.isfinite(centres[i, a])
        usable[i] = ok
        inferred[i] = ok and states[i] == inferred_state
        n_used += ok
        n_inferred += inferred[i]
    return n_used, n_inferred


@njit(cache=True)
def measured_centres(centres: np.ndarray, bias: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """(c, 3) a new array: `centres` less `bias` (3,) where usable, NaN elsewhere."""
    out = np.empty(centres.shape)
    for i in range(centres.shape[0]):
        for a in range(3):
            out[i, a] = centres[i, a] - bias[a] if usable[i] else np.nan
    return out


@njit(cache=True)
def clamp(
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    n_coords: int,
    moved: np.ndarray,
    delta: np.ndarray,
    below: np.ndarray,
) -> int:
    """Clamp X into [lower, upper] in place (the restricted gain with W = I); returns how many moved.

    moved[:k], delta[:k] = X̃ − X̂ and below[:k] describe the k clamped components. A coordinate held
    at a limit stops there (inelastic bound): the parts of its θ̇ and θ̈ pointing out of the range
    are zeroed, or every prediction would carry it back beyond the limit.
    """
    k = 0
    for i in range(x.size):
        value = x[i]
        if value < lower[i]:
            moved[k], delta[k], below[k] = i, value - lower[i], True
            x[i] = lower[i]
            k += 1
        elif value > upper[i]:
            moved[k], delta[k], below[k] = i, value - upper[i], False
            x[i] = upper[i]
            k += 1
    for m in range(k):
        i = moved[m]
        if i < n_coords:
            for rate in (n_coords + i, 2 * n_coords + i):
                if below[m]:
                    x[rate] = max(x[rate], 0.0)
                else:
                    x[rate] = min(x[rate], 0.0)
    return k


# Where P − AᵀA's upper block triangle is cut into row blocks (fractions of the state's size): the three
# GEMMs do 67 % of the full product's multiply-adds. Measured at n = 93, m = 45 (docs/filter.md, "Speed"):
# 11.6 µs with the mirroring against 13.9 for the full GEMM and subtraction, 11.9 with two blocks.
_GRAM_CUTS = (0.43, 0.75)


@njit(cache=True)
def subtract_gram_upper(p: np.ndarray, a: np.ndarray) -> None:
    """In place: P ← P − AᵀA for A (m, n), P (n, n) symmetric, AᵀA as a symmetric rank-m update.

    The upper block triangle by GEMMs straight into P (α = −1, β = 1), one row block at a time from its
    diagonal to the last column, then each block's part right of its diagonal block mirrored below it.
    The diagonal blocks are exactly symmetric as computed (GEMM sums (i, j) and (j, i) alike), the rest
    by the mirror: P stays exactly symmetric (tests hold it). OpenBLAS's dsyrk is slower here than the
    full GEMM (docs/filter.md, "Speed").
    """
    m, n = a.shape
    flat_a, flat_p = a.reshape(-1), p.reshape(-1)
    cuts = np.array([0, int(_GRAM_CUTS[0] * n), int(_GRAM_CUTS[1] * n), n])
    for block in range(3):
        first, end = cuts[block], cuts[block + 1]
        if end > first:  # C[first:end, first:] = A[:, first:end]ᵀ A[:, first:], subtracted in place
            view_a, view_p = flat_a[first:], flat_p[first * n + first :]
            multiply(end - first, n - first, m, -1.0, view_a, n, True, view_a, n, False, 1.0, view_p, n)
    for block in range(3):
        first, end = cuts[block], cuts[block + 1]
        for i in range(first, end):
            for j in range(end, n):
                p[j, i] = p[i, j]


@njit(cache=True)
def update(
    x: np.ndarray,
    p: np.ndarray,
    observed: np.ndarray,
    jacobian: np.ndarray,
    predicted: np.ndarray,
    centres: np.ndarray,
    usable: np.ndarray,
    variances: np.ndarray,
    pelvis_pairs: np.ndarray,
    pelvis_correlation: float,
    robust_threshold: float,
    monitored: np.ndarray,
) -> tuple[int, np.ndarray, float, float, float]:
    """The unconstrained measurement update with the usable joint centres.

    `observed`: the state indices of the model parameters (θ and L); `jacobian` (45, n_obs) and
    `predicted` (15, 3): the kinematics at the prior; `centres` (15, 3): the measurement; `variances`
    (45,): R's diagonal (inferred centres already inflated); `pelvis_pairs` (k, 2): rows (of the 45)
    whose errors correlate with `pelvis_correlation`. With S = L Lᵀ and A = L⁻¹ J P⁻[observed, :]:
    X̃ = X⁻ + Aᵀ L⁻¹ v and P = P⁻ − AᵀA, written over P⁻ in `p` (unless the status says S is not
    positive definite: then `p` is untouched).

    Robust per joint (`robust_threshold` d² > 0): a joint centre whose own normalised innovation
    d² = Σ v²/S over its three axes exceeds the threshold has its R scaled by d²/threshold before S is
    factorised, so that its weight in the update falls as it strays (a Cauchy-like M-estimator
    weight: one joint centre far off moves the estimate by a bounded amount instead of dragging the
    chain, and never triggers a restart by itself).

    Returns (status, X̃, vᵀS⁻¹v, the worst joint's own normalised innovation, the worst joint's
    distance from its prediction in m; both before any down-weighting, over the `monitored` (15,)
    joint centres only).
    """
    size, n_obs = x.size, observed.size
    rows = np.empty(3 * usable.sum(), dtype=np.int64)
    local = np.full(3 * usable.size, -1, dtype=np.int64)
    m = 0
    for c in range(usable.size):
        if usable[c]:
            for axis in range(3):
                rows[m] = 3 * c + axis
                local[3 * c + axis] = m
                m += 1
    # Copies by explicit loops: a numba slice assignment per row costs ~40 ns more than its elements.
    jac = np.empty((m, n_obs))
    rhs_v = np.empty(m)
    for r in range(m):
        for b in range(n_obs):
            jac[r, b] = jacobian[rows[r], b]
        rhs_v[r] = centres[rows[r] // 3, rows[r] % 3] - predicted[rows[r] // 3, rows[r] % 3]
    p_oo = np.empty((n_obs, n_obs))
    for i in range(n_obs):
        for k in range(n_obs):
            p_oo[i, k] = p[observed[i], observed[k]]
    jac_t = np.empty((n_obs, m))  # Jᵀ as its own C-order array: OpenBLAS's small "nn" GEMM beats "nt"
    for r in range(m):
        for k in range(n_obs):
            jac_t[k, r] = jac[r, k]
    s = np.dot(np.dot(jac, p_oo), jac_t)
    for r in range(m):
        s[r, r] += variances[rows[r]]
    for q in range(pelvis_pairs.shape[0]):
        i, j = local[pelvis_pairs[q, 0]], local[pelvis_pairs[q, 1]]
        if i >= 0 and j >= 0:
            extra = pelvis_correlation * np.sqrt(variances[rows[i]] * variances[rows[j]])
            s[i, j] += extra
            s[j, i] += extra
    # Per joint (before S is factorised): one lost limb shows here long before it moves the frame's NIS.
    worst_joint, worst_offset = 0.0, 0.0
    for c in range(m // 3):
        normalised, squared = 0.0, 0.0
        for axis in range(3):
            r = 3 * c + axis
            normalised += rhs_v[r] * rhs_v[r] / s[r, r]
            squared += rhs_v[r] * rhs_v[r]
        if monitored[rows[3 * c] // 3]:
            worst_joint = max(worst_joint, normalised)
            worst_offset = max(worst_offset, np.sqrt(squared))
        if robust_threshold > 0.0 and normalised > robust_threshold:
            inflate = normalised / robust_threshold - 1.0
            for axis in range(3):
                r = 3 * c + axis
                s[r, r] += inflate * variances[rows[r]]
    if not cholesky_upper(s):
        return UPDATE_NOT_POSITIVE_DEFINITE, x.copy(), 0.0, worst_joint, worst_offset
    # W = L⁻¹ J and w = L⁻¹ v in one forward substitution: v is the last column of [J v].
    jac_v = np.empty((m, n_obs + 1))
    for r in range(m):
        for b in range(n_obs):
            jac_v[r, b] = jac[r, b]
        jac_v[r, n_obs] = rhs_v[r]
    solve_lower(s, jac_v)
    for r in range(m):
        rhs_v[r] = jac_v[r, n_obs]
    # A = W P⁻[observed, :] (m, size): one GEMM per run of consecutive observed indices (θ, then L), on
    # P's rows in place (no gathered copy of P⁻[observed, :]; measured 1.4 µs faster than gather + GEMM),
    # W read where the substitution left it, in [W w] (rows n_obs + 1 apart).
    a = np.empty((m, size)) if n_obs else np.zeros((m, size))
    flat_p, flat_w, flat_a = p.reshape(-1), jac_v.reshape(-1), a.reshape(-1)
    w_stride = n_obs + 1
    first = 0
    while first < n_obs:
        last = first + 1
        while last < n_obs and observed[last] == observed[last - 1] + 1:
            last += 1
        beta = 0.0 if first == 0 else 1.0
        start = observed[first] * size
        multiply(
            m, size, last - first, 1.0, flat_w[first:], w_stride, False, flat_p[start:], size, False, beta, flat_a, size
        )
        first = last
    nis_sum = np.dot(rhs_v, rhs_v)
    x_new = x + np.dot(rhs_v, a)
    subtract_gram_upper(p, a)
    if not np.isfinite(nis_sum + x_new.sum()):
        return UPDATE_NOT_FINITE, x_new, nis_sum, worst_joint, worst_offset
    return UPDATE_OK, x_new, nis_sum, worst_joint, worst_offset


@njit(cache=True)
def add_restricted_gain_term(p: np.ndarray, moved: np.ndarray, delta: np.ndarray, k: int, nis_sum: float) -> None:
    """Joseph form of the restricted gain: P += δδᵀ / (vᵀS⁻¹v) on the k moved components, δ = X̃ − X̂."""
    for a in range(k):
        for b in range(k):
            p[moved[a], moved[b]] += delta[a] * delta[b] / nis_sum


@njit(cache=True)
def scalar_update(
    x: np.ndarray, p: np.ndarray, index: np.ndarray, row: np.ndarray, residual: float, variance: float
) -> None:
    """One scalar measurement with H = row on the components `index`, in place: x += K r, P −= K S Kᵀ
    (K = P Hᵀ / S, S = H P Hᵀ + variance); P stays exactly symmetric."""
    n = x.size
    ph = np.zeros(n)
    for j in range(index.size):
        column, weight = index[j], row[j]
        for i in range(n):
            ph[i] += p[i, column] * weight
    s = variance
    for j in range(index.size):
        s += row[j] * ph[index[j]]
    gain = residual / s
    for i in range(n):
        x[i] += ph[i] * gain
    for i in range(n):
        scaled = ph[i] / s
        for k in range(i + 1):
            value = p[i, k] - scaled * ph[k]
            p[i, k] = value
            p[k, i] = value


@njit(cache=True)
def coordinate_update(x: np.ndarray, p: np.ndarray, coordinate: int, value: float, variance: float) -> None:
    """One state component measured at `value` with `variance` (H = its unit row), in place: the
    pseudo-measurements that hold a coordinate towards a value (a hinge's raw angle, a rest pose,
    a neutral lumbar) as `scalar_update`."""
    scalar_update(x, p, np.array([coordinate]), np.ones(1), value - x[coordinate], variance)


@njit(cache=True)
def coordinates_update(
    x: np.ndarray, p: np.ndarray, coordinates: np.ndarray, values: np.ndarray, variance: float
) -> None:
    """`coordinate_update` of each `coordinates[k]` measured at `values[k]` (NaN: not measured), in turn,
    with one `variance`: a prior's several coordinates in one call."""
    for k in range(coordinates.size):
        if np.isfinite(values[k]):
            coordinate_update(x, p, coordinates[k], values[k], variance)


@njit(cache=True)
def anatomical_branches(
    x: np.ndarray, p: np.ndarray, ball_joints: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_coords: int
) -> bool:
    """filter.restarts.prefer_anatomical_branches compiled (its docstring says what and why): in place on
    (x, P), every ball joint (rows of `ball_joints` (joints, 3)) whose Euler twin, shifted by 2π into its
    bounds (`lower`, `upper` over the state) nearest to zero, is nearer to zero by more than 0.25 rad²
    goes onto it; its middle angle's rows and columns of P change sign. Returns whether anything moved.

    The arithmetic is the numpy formulation's, operation for operation (twin = θ + π, π − θ, θ + π;
    shifts −2π, 0, 2π; squared norms summed in order), so the result is the same bit for bit."""
    half_pi, two_pi = 0.5 * np.pi, 2.0 * np.pi
    shifts = (-two_pi, 0.0, two_pi)
    far = False  # with every angle within ±π/2 the twin (each angle at least π/2 from zero) cannot be nearer
    for j in range(ball_joints.shape[0]):
        for a in range(3):
            far = far or not (abs(x[ball_joints[j, a]]) <= half_pi)
    if not far:
        return False
    moved = False
    twin = np.empty(3)
    for j in range(ball_joints.shape[0]):
        feasible = True
        twin_norm, current_norm = 0.0, 0.0
        for a in range(3):
            i = ball_joints[j, a]
            current = x[i]
            flipped = np.pi - current if a == 1 else current + np.pi
            best, best_distance, best_inside = flipped + shifts[0], np.inf, False
            for k in range(3):  # the shift that lands inside the bounds nearest to zero (the first of ties)
                shifted = flipped + shifts[k]
                inside = lower[i] <= shifted <= upper[i]
                distance = abs(shifted) if inside else np.inf
                if distance < best_distance:
                    best, best_distance, best_inside = shifted, distance, inside
            twin[a] = best
            feasible = feasible and best_inside
            twin_norm += best * best
            current_norm += current * current
        if not (feasible and twin_norm + 0.25 < current_norm):
            continue
        moved = True
        middle = ball_joints[j, 1]
        for a in range(3):
            x[ball_joints[j, a]] = twin[a]
        x[n_coords + middle] *= -1.0
        x[2 * n_coords + middle] *= -1.0
        for index in (middle, n_coords + middle, 2 * n_coords + middle):
            for c in range(p.shape[1]):
                p[index, c] *= -1.0
        for index in (middle, n_coords + middle, 2 * n_coords + middle):
            for r in range(p.shape[0]):
                p[r, index] *= -1.0
    return moved


@njit(cache=True)
def predict_clamped(
    x: np.ndarray,
    p: np.ndarray,
    sigma2: np.ndarray,
    dt: float,
    lower: np.ndarray,
    upper: np.ndarray,
    moved: np.ndarray,
    delta: np.ndarray,
    below: np.ndarray,
    clamp_prior: bool,
) -> int:
    """`predict`, then (with `clamp_prior`) `clamp` of the prior into [lower, upper]: one call of a
    step instead of two; returns how many components the clamp moved (0 without it)."""
    predict(x, p, sigma2, dt)
    return clamp(x, lower, upper, sigma2.size, moved, delta, below) if clamp_prior else 0


@njit(cache=True)
def update_clamped(
    x: np.ndarray,
    p: np.ndarray,
    observed: np.ndarray,
    jacobian: np.ndarray,
    predicted: np.ndarray,
    centres: np.ndarray,
    usable: np.ndarray,
    variance: np.ndarray,
    inferred: np.ndarray,
    contact: np.ndarray,
    inferred_factor: float,
    contact_variance: float,
    variances: np.ndarray,
    pelvis_pairs: np.ndarray,
    pelvis_correlation: float,
    robust_threshold: float,
    monitored: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    n_coords: int,
    moved: np.ndarray,
    delta: np.ndarray,
    below: np.ndarray,
    clamp_posterior: bool,
) -> tuple[int, float, float, float, int]:
    """One step's measurement update in one call: R's diagonal into `variances`
    (`measurement_variances`), `update`, and with `clamp_posterior` the posterior's `clamp` and the
    restricted-gain term (`add_restricted_gain_term`), as the filter does them one by one when a prior
    runs between the update and the clamp. X̃ (clamped, with `clamp_posterior`) is written over `x` when
    the status is UPDATE_OK; otherwise `x` is left as it was. Returns `update`'s status, vᵀS⁻¹v and
    worst joint, and how many components moved: scalars only, because every array a compiled function
    returns to Python costs its boxing (~1 µs), more than the copy into `x`."""
    measurement_variances(variance, inferred, contact, inferred_factor, contact_variance, variances)
    status, x_new, nis_sum, worst_joint, worst_offset = update(
        x,
        p,
        observed,
        jacobian,
        predicted,
        centres,
        usable,
        variances,
        pelvis_pairs,
        pelvis_correlation,
        robust_threshold,
        monitored,
    )
    k = 0
    if status == UPDATE_OK:
        if clamp_posterior:
            k = clamp(x_new, lower, upper, n_coords, moved, delta, below)
            if k and nis_sum > 0.0:
                add_restricted_gain_term(p, moved, delta, k, nis_sum)
        for i in range(x.size):
            x[i] = x_new[i]
    return status, nis_sum, worst_joint, worst_offset, k
