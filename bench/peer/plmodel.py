"""Loads a model written by `piezolink export --format mat` for the scipy peers.

The second-order form Mq q'' + Dq q' + Kq q = Bq u, y = Cq q (paper's coordinates q) is read as
written. For the reduced FEM, Kq is the Schur complement KM - KC' KE^-1 KC: it is taken from the
file when the export wrote it dense (small models), otherwise formed here from the sparse KM, KC,
KE (a dense n x n result, as any scipy user would have to build it).
"""
import numpy as np
import scipy.io
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def _name(cell):
    return str(np.asarray(cell).ravel()[0])


class Model:
    def __init__(self, path):
        d = scipy.io.loadmat(path)
        self.kind = _name(d["model"])
        self.M = sp.csc_matrix(d["Mq"])
        self.n = self.M.shape[0]
        self.B = np.asarray(d["Bq"], dtype=float)
        self.C = np.asarray(d["Cq"], dtype=float)
        self.inputs = [_name(c) for c in d["input_names"].ravel()]
        self.outputs = [_name(c) for c in d["output_names"].ravel()]
        D = d.get("Dq")
        self.D = None if D is None or (sp.issparse(D) and D.nnz == 0) or (not sp.issparse(D) and not np.any(D)) else D
        self.reduced = "KM" in d
        if self.reduced:
            self.KM = sp.csc_matrix(d["KM"])
            self.KC = sp.csc_matrix(d["KC"])
            self.KE = sp.csc_matrix(d["KE"])
            self._KE_lu = spla.splu(self.KE)
            Kq = d.get("Kq")
            self.K_dense = np.asarray(Kq, dtype=float) if Kq is not None else None
            self.K = None
        else:
            self.K = sp.csc_matrix(d["Kq"])
            self.K_dense = None
        self.A = d.get("A")

    def stiffness_apply(self, q):
        """K q, O(n): the Schur complement applied through the sparse KE factor."""
        if self.reduced:
            return self.KM @ q - self.KC.T @ self._KE_lu.solve(self.KC @ q)
        return self.K @ q

    def stiffness_dense(self):
        """K as a dense n x n array."""
        if self.K is not None:
            return self.K.toarray()
        if self.K_dense is None:
            X = self._KE_lu.solve(self.KC.toarray())
            self.K_dense = self.KM.toarray() - self.KC.T @ X
        return self.K_dense

    def damping_dense(self):
        if self.D is None:
            return np.zeros((self.n, self.n))
        return self.D.toarray() if sp.issparse(self.D) else np.asarray(self.D, dtype=float)

    def mass_dense(self):
        return self.M.toarray()
