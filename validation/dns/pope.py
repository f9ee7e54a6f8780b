"""Pope's model spectrum (Turbulent Flows, 2000, eq. 6.246), constants
C = 1.5, p0 = 2, beta = 5.2, c_L = 6.78, c_eta = 0.40 (his high-Re values)."""
import numpy as np


def pope(kappa, eps, nu, L, C=1.5, p0=2.0, beta=5.2, cL=6.78, ceta=0.40):
    eta = (nu**3 / eps) ** 0.25
    fL = (kappa * L / np.sqrt((kappa * L) ** 2 + cL)) ** (5.0 / 3.0 + p0)
    feta = np.exp(-beta * (((kappa * eta) ** 4 + ceta**4) ** 0.25 - ceta))
    return C * eps ** (2.0 / 3.0) * kappa ** (-5.0 / 3.0) * fL * feta
