"""The frms model (N modes, parameters of docs/frms-model.md) as an explicit ODE for SciPy's
BDF and Radau, for a rough comparison with our solver: the same hand-derived equations as
test-support/src/frms.rs, with the constant mass and inductance matrices inverted once.
Run: python3 bench/scipy/frms_scipy.py
"""
import sys, time
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

def beta(k):
    g = lambda b: np.cos(b) + 1.0 / np.cosh(b)
    return brentq(g, (k - 1) * np.pi + 1e-9, k * np.pi)

def model(n, f=50.0):
    L, b, h, E, rho, m_e = 0.4, 0.045, 0.003, 25.24e9, 2030.0, 1.0
    J_R, L_b, D, rho_b, B, g, m_s, mu, v_s = 0.005, 0.8, 0.01, 7850.0, 5e-4, 9.8, 2.0, 0.1, 1e-3
    p, psi, R, L_s, M = 4.0, 0.3, 3.201, 1.5455e-3, -0.6955e-3
    U = 133.91 * (f / 50.0) ** 0.5
    r = D / 2; A = b * h; I = b * h**3 / 12; J_b = np.pi * rho_b * D**4 * L_b / 32; mb = rho * A * L
    betas = np.array([beta(k) for k in range(1, n + 1)])
    eps = np.exp(-betas)
    sigma = (1 + eps**2 + 2 * eps * np.cos(betas)) / (1 - eps**2 + 2 * eps * np.sin(betas))
    a = 2 * sigma / betas
    c = np.array([2.0 if k % 2 == 1 else -2.0 for k in range(1, n + 1)])
    K = E * I * betas**4 / L**3
    Mm = np.zeros((n + 1, n + 1))
    Mm[0, 0] = J_R + J_b + (m_s + mb + m_e) * r * r
    Mm[0, 1:] = Mm[1:, 0] = r * (mb * a + m_e * c)
    Mm[1:, 1:] = mb * np.eye(n) + m_e * np.outer(c, c)
    Minv = np.linalg.inv(Mm)
    Lm = np.full((3, 3), M) + (L_s - M) * np.eye(3)
    Linv = np.linalg.inv(Lm)
    ph = np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
    sup = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    fr = r * mu * m_s * g

    def rhs(t, y):
        th, q, om, v, i = y[0], y[1:n + 1], y[n + 1], y[n + 2:2 * n + 2], y[2 * n + 2:2 * n + 5]
        s = np.sin(p * th - ph)
        u = U * np.sin(2 * np.pi * f * t - sup)
        fric = fr * np.tanh(r * om / v_s)
        force = np.concatenate(([-B * om - p * psi * (i @ s) - fric], -K * q))
        acc = Minv @ force
        di = Linv @ (u - R * i + p * psi * om * s)
        dW = -B * om**2 - R * (i @ i) + u @ i - om * fric
        return np.concatenate(([om], v, acc, di, [dW]))
    return rhs

if __name__ == "__main__":
    for n in [int(a) for a in sys.argv[1:]] or [2]:
        rhs = model(n)
        for method in ["BDF", "Radau"]:
            for rtol in [1e-6]:
                t0 = time.perf_counter()
                sol = solve_ivp(rhs, (0, 0.5), np.zeros(2 * n + 6), method=method, rtol=rtol, atol=1e-3 * rtol)
                dt = time.perf_counter() - t0
                peak = sol.y[n + 1].max() * 60 / (2 * np.pi)
                print(f"N={n} {method} rtol={rtol:g}: {dt:.2f} s, steps={len(sol.t) - 1}, nfev={sol.nfev}, njev={sol.njev}, nlu={sol.nlu}, Mp={100 * (peak - 750) / 750:.3f} %, status={sol.status}")
