"""Pope's model spectrum (Turbulent Flows, 2000, eq. 6.246), constants
C = 1.5, p0 = 2, beta = 5.2, c_L = 6.78, c_eta = 0.40 (his high-Re values),
and c_L, c_eta fitted to a field's own k and eps (his section 6.5.3: the
spectrum integrates to k, and 2 nu kappa^2 E to eps)."""
import numpy as np


def pope(kappa, eps, nu, L, C=1.5, p0=2.0, beta=5.2, cL=6.78, ceta=0.40):
    eta = (nu**3 / eps) ** 0.25
    fL = (kappa * L / np.sqrt((kappa * L) ** 2 + cL)) ** (5.0 / 3.0 + p0)
    feta = np.exp(-beta * (((kappa * eta) ** 4 + ceta**4) ** 0.25 - ceta))
    return C * eps ** (2.0 / 3.0) * kappa ** (-5.0 / 3.0) * fL * feta


def integrals(k, eps, nu, cL, ceta):
    """int E dkappa and 2 nu int kappa^2 E dkappa of the model with L = k^1.5/eps."""
    eta = (nu**3 / eps) ** 0.25
    kappa = np.logspace(-6, 2, 4000) / eta
    E = pope(kappa, eps, nu, k**1.5 / eps, cL=cL, ceta=ceta)
    return np.trapezoid(E, kappa), np.trapezoid(2 * nu * kappa**2 * E, kappa)


def fit_constants(k, eps, nu):
    """c_L and c_eta for which the model has the field's k and eps: for each
    c_eta, c_L by bisection on the energy (more c_L, less energy); c_eta by
    bisection on the dissipation (more c_eta, less damping of f_eta, more
    dissipation)."""
    def cl_for(ceta):
        lo, hi = 1e-4, 1e4
        for _ in range(80):
            mid = np.sqrt(lo * hi)
            lo, hi = (mid, hi) if integrals(k, eps, nu, mid, ceta)[0] > k else (lo, mid)
        return np.sqrt(lo * hi)
    lo, hi = 0.0, 2.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if integrals(k, eps, nu, cl_for(mid), mid)[1] > eps else (mid, hi)
    ceta = 0.5 * (lo + hi)
    return cl_for(ceta), ceta
