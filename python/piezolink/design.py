"""Control design on dense state-space matrices (src/design, SLICOT): LQR, steady-state Kalman
filter, LQG and balanced truncation. Continuous time for Ts = 0, discrete with sample time Ts (s)
for Ts > 0. Arrays in any layout; results are numpy arrays."""
import collections
import ctypes

import numpy as np

from . import _lib
from .errors import InvalidInput, check

Lqr = collections.namedtuple("Lqr", "K X poles")
Kalman = collections.namedtuple("Kalman", "L P poles")
Lqg = collections.namedtuple("Lqg", "Ac Bc Cc Dc poles")
Balred = collections.namedtuple("Balred", "A B C D hsv bound order stable_order")


def _m(a, shape, what, optional=False):
    if a is None:
        if optional:
            return None
        raise InvalidInput("%s: missing" % what)
    m = np.asarray(a, dtype=float)
    if m.ndim < 2 and m.size == shape[0] * shape[1] and 1 in shape:
        m = m.reshape(shape)
    if m.shape != tuple(shape):
        raise InvalidInput("%s: shape %s (allowed: %d x %d)" % (what, m.shape, shape[0], shape[1]))
    return np.asfortranarray(m)


def _p(a):
    return None if a is None else a.ctypes.data


def _poles(re, im):
    return re + 1j * im


def lqr(A, B, Q, R, N=None, Ts=0.0):
    """u = -K x minimizing the integral (Ts = 0) or sum of x'Qx + u'Ru + 2x'Nu (pl_lqr):
    Lqr(K m x n, X the Riccati solution, poles of A - B K)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    m = B.shape[1]
    A, B = _m(A, (n, n), "A"), _m(B, (n, m), "B")
    Q, R, N = _m(Q, (n, n), "Q"), _m(R, (m, m), "R"), _m(N, (n, m), "N", True)
    K = np.zeros((m, n), order="F")
    X = np.zeros((n, n), order="F")
    re, im = np.zeros(n), np.zeros(n)
    e = _lib.Error()
    check(_lib.lib.pl_lqr(n, m, _p(A), _p(B), _p(Q), _p(R), _p(N), float(Ts), _p(K), _p(X), _p(re),
                          _p(im), ctypes.byref(e)), e)
    return Lqr(K, X, _poles(re, im))


def kalman(A, G, C, Qn, Rn, Nn=None, Ts=0.0):
    """Steady-state Kalman filter of x' = A x + B u + G w, y = C x + D u + v (pl_kalman):
    Kalman(L n x p, P the error covariance, poles of A - L C)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    G = np.asarray(G, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(-1, n)
    mw, p = G.shape[1], C.shape[0]
    A, G, C = _m(A, (n, n), "A"), _m(G, (n, mw), "G"), _m(C, (p, n), "C")
    Qn, Rn, Nn = _m(Qn, (mw, mw), "Qn"), _m(Rn, (p, p), "Rn"), _m(Nn, (mw, p), "Nn", True)
    L = np.zeros((n, p), order="F")
    P = np.zeros((n, n), order="F")
    re, im = np.zeros(n), np.zeros(n)
    e = _lib.Error()
    check(_lib.lib.pl_kalman(n, mw, p, _p(A), _p(G), _p(C), _p(Qn), _p(Rn), _p(Nn), float(Ts), _p(L),
                             _p(P), _p(re), _p(im), ctypes.byref(e)), e)
    return Kalman(L, P, _poles(re, im))


def lqg(A, B, C, D, K, L, Ts=0.0):
    """The LQG controller from y to u of the gains K (lqr) and L (kalman) (pl_lqg):
    Lqg(Ac, Bc, Cc, Dc, closed-loop poles)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(-1, n)
    m, p = B.shape[1], C.shape[0]
    A, B, C = _m(A, (n, n), "A"), _m(B, (n, m), "B"), _m(C, (p, n), "C")
    D = _m(D, (p, m), "D", True)
    K, L = _m(K, (m, n), "K"), _m(L, (n, p), "L")
    Ac = np.zeros((n, n), order="F")
    Bc = np.zeros((n, p), order="F")
    Cc = np.zeros((m, n), order="F")
    Dc = np.zeros((m, p), order="F")
    re, im = np.zeros(2 * n), np.zeros(2 * n)
    e = _lib.Error()
    check(_lib.lib.pl_lqg(n, m, p, _p(A), _p(B), _p(C), _p(D), _p(K), _p(L), float(Ts), _p(Ac), _p(Bc),
                          _p(Cc), _p(Dc), _p(re), _p(im), ctypes.byref(e)), e)
    return Lqg(Ac, Bc, Cc, Dc, _poles(re, im))


def balred(A, B, C, D=None, Ts=0.0, order=-1, tol=0.0, alpha=0.0):
    """Balanced truncation of the stable part, the unstable and marginal part (the rigid mode)
    kept (pl_balred): order >= 0 the reduced order, order < 0 keep Hankel singular values
    above tol. Balred(A, B, C, D reduced, hsv of the stable part, bound, order, stable_order)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(-1, n)
    m, p = B.shape[1], C.shape[0]
    A, B, C = _m(A, (n, n), "A"), _m(B, (n, m), "B"), _m(C, (p, n), "C")
    D = _m(D, (p, m), "D", True)
    Ar = np.zeros(n * n)
    Br = np.zeros(n * m)
    Cr = np.zeros(p * n)
    Dr = np.zeros((p, m), order="F")
    hsv = np.zeros(n)
    bound = ctypes.c_double()
    nr, ns = ctypes.c_int(), ctypes.c_int()
    e = _lib.Error()
    check(_lib.lib.pl_balred(n, m, p, _p(A), _p(B), _p(C), _p(D), float(Ts), float(alpha), int(order),
                             float(tol), ctypes.byref(nr), ctypes.byref(ns), _p(Ar), _p(Br), _p(Cr),
                             _p(Dr), _p(hsv), ctypes.byref(bound), ctypes.byref(e)), e)
    k = nr.value
    return Balred(Ar[:k * k].reshape(k, k, order="F").copy(), Br[:k * m].reshape(k, m, order="F").copy(),
                  Cr[:p * k].reshape(p, k, order="F").copy(), Dr if D is not None else np.zeros((p, m)),
                  hsv[:ns.value].copy(), bound.value, k, ns.value)
