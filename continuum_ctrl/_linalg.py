"""Factorised shifted solves (c·I − A) x = b for a sparse banded A, real or complex c.

The chain's operators are (block) tridiagonal. In the order that makes the band narrowest
(the given order, or reverse Cuthill–McKee's) LAPACK's tridiagonal or banded LU costs O(N)
per factorisation and per solve. Wide-band matrices fall back to SuperLU. Callers work in
the permuted order (:attr:`ShiftedSolverFactory.perm`) so that no solve permutes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import lapack
from scipy.sparse.csgraph import reverse_cuthill_mckee
from scipy.sparse.linalg import splu

from .errors import SimulationError

__all__ = ["ShiftedSolverFactory"]

MAX_BAND = 16
Solve = Callable[[NDArray], NDArray]


def _bandwidth(a: sp.coo_matrix) -> tuple[int, int]:
    off = a.row.astype(np.int64) - a.col
    return int(max(0, off.max(initial=0))), int(max(0, -off.min(initial=0)))


class ShiftedSolverFactory:
    """Factorises c·I − A for scalar shifts c; ``A`` is given already permuted or not.

    Attributes
    ----------
    perm : ndarray
        The symmetric permutation applied: the factory's matrix is ``A[perm][:, perm]``.
    matrix : scipy.sparse.csr_matrix
        That permuted matrix (use it, and vectors ``v[perm]``, in the caller's loop).
    """

    def __init__(self, A: sp.spmatrix) -> None:
        # a private canonical copy: the band arrays below reference its data, and scipy
        # sorts indices / sums duplicates of a CSR in place on many operations (abs(A) did,
        # which re-paired rows and columns of a non-canonical PI closed loop)
        a = sp.csr_matrix(A, copy=True)
        a.sum_duplicates()
        a.sort_indices()
        n = a.shape[0]
        kl, ku = _bandwidth(a.tocoo())
        perm = np.arange(n, dtype=np.intp)
        if max(kl, ku) > MAX_BAND:
            rcm = reverse_cuthill_mckee(a, symmetric_mode=False).astype(np.intp)
            kl2, ku2 = _bandwidth(a[rcm][:, rcm].tocoo())
            if max(kl2, ku2) < max(kl, ku):
                perm, kl, ku = rcm, kl2, ku2
                a = a[perm][:, perm].tocsr()
        self.n, self.kl, self.ku = n, kl, ku
        self.perm = perm
        self.matrix = a
        if kl <= 1 and ku <= 1 and n >= 3:  # LAPACK's gttrf needs n >= 3
            self.kind = "tridiagonal"
        elif max(kl, ku) <= MAX_BAND:
            self.kind = "banded"
        else:
            self.kind = "sparse"
        if self.kind == "tridiagonal":
            self._lower = a.diagonal(-1).copy()
            self._main = a.diagonal(0).copy()
            self._upper = a.diagonal(1).copy()
            # −lower and −upper per dtype, made once (LAPACK's gttrf works on copies)
            self._off: dict[type, tuple[NDArray, NDArray]] = {}
        elif self.kind == "banded":
            coo = a.tocoo()
            self._rows = kl + ku + coo.row - coo.col
            self._cols = coo.col.copy()
            self._data = coo.data.copy()

    def factor(self, c: complex, *, overwrite_b: bool = False) -> Solve:
        """Return ``solve(b)`` for (c I − A) x = b in the permuted order, b of shape (n,).

        With ``overwrite_b`` the LAPACK paths may solve in place in b when it already has
        the factor's dtype (callers that pass temporaries save a copy per solve).
        """
        is_complex = isinstance(c, complex) and c.imag != 0.0
        dtype = np.complex128 if is_complex else np.float64
        shift = complex(c) if is_complex else float(np.real(c))
        if self.kind == "tridiagonal":
            return self._factor_tridiagonal(shift, dtype, overwrite_b)
        if self.kind == "banded":
            return self._factor_banded(shift, dtype, overwrite_b)
        m = sp.identity(self.n, dtype=dtype, format="csc") * shift - self.matrix.astype(dtype)
        lu_sp = splu(m.tocsc())
        return lambda b: lu_sp.solve(np.asarray(b, dtype=dtype))

    def _factor_tridiagonal(
        self, shift: complex | float, dtype: type, overwrite_b: bool = False
    ) -> Solve:
        trf, trs = (
            (lapack.zgttrf, lapack.zgttrs)
            if dtype is np.complex128
            else (lapack.dgttrf, lapack.dgttrs)
        )
        if dtype not in self._off:
            self._off[dtype] = ((-self._lower).astype(dtype), (-self._upper).astype(dtype))
        dl, du = self._off[dtype]
        d: NDArray = np.asarray(shift - self._main, dtype=dtype)  # fresh: no second copy
        # dl and du are copied (overwrite_dl = overwrite_du = 0); d is ours to overwrite
        dl, d, du, du2, ipiv, info = trf(dl, d, du, overwrite_d=True)
        if info != 0:
            raise SimulationError(f"tridiagonal LU of (cI − A) failed (LAPACK info={info})")

        def solve(b: NDArray) -> NDArray:
            x, info2 = trs(
                dl, d, du, du2, ipiv, np.asarray(b, dtype=dtype), overwrite_b=overwrite_b
            )
            if info2 != 0:
                raise SimulationError(f"tridiagonal solve failed (LAPACK info={info2})")
            return x

        return solve

    def _factor_banded(
        self, shift: complex | float, dtype: type, overwrite_b: bool = False
    ) -> Solve:
        kl, ku = self.kl, self.ku
        ab = np.zeros((2 * kl + ku + 1, self.n), dtype=dtype)
        ab[self._rows, self._cols] = -self._data
        ab[kl + ku] += shift
        trf, trs = (
            (lapack.zgbtrf, lapack.zgbtrs)
            if dtype is np.complex128
            else (lapack.dgbtrf, lapack.dgbtrs)
        )
        lu, piv, info = trf(ab, kl, ku, overwrite_ab=True)
        if info != 0:
            raise SimulationError(f"banded LU of (cI − A) failed (LAPACK info={info})")

        def solve(b: NDArray) -> NDArray:
            x, info2 = trs(lu, kl, ku, np.asarray(b, dtype=dtype), piv, overwrite_b=overwrite_b)
            if info2 != 0:
                raise SimulationError(f"banded solve failed (LAPACK info={info2})")
            return x

        return solve
