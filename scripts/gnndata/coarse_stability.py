"""How far a contact law whose force lags its static law can step (issue 17's frontier).

    PYTHONPATH=scripts .venv/bin/python -m gnndata.coarse_stability

One mode of frequency omega of a packing under the explicit update x_{n+1} = 2 x_n - x_{n-1}
- c (x_n - x_{n-1}) - dt^2 F_n / m (velocity Verlet's positions, with a drag c per step), with the
force relaxing towards the static law K x at rate lambda per step and an incremental stiffness
s K:  F_n = (1 - lambda) F_{n-1} + s K (x_n - x_{n-1}) + lambda K x_n.  In equilibrium F = K x (the
stress of the static law, whatever lambda, s, c), while the force's response to a step change of
x is s K at once and K after about 1/lambda steps. For h^2 = (omega dt)^2 up to H, the script
searches s and c for the largest lambda whose update has spectral radius <= 1 for every mode
h^2 in (0, H]. lambda = 1, s = 0, c = 0 is the ordinary law, stable up to H = 4.
"""

import numpy as np
from .cli import backstop


def spectral_radius(h2: float, s: float, lam: float, c: float) -> float:
    m = np.array([[2 - h2 * (s + lam) - c, -1 + h2 * s + c, -h2 * (1 - lam)], [1, 0, 0], [s + lam, -s, 1 - lam]])
    return float(max(abs(np.linalg.eigvals(m))))


def largest_stable_rate(H: float) -> tuple[float, float, float]:
    modes = np.concatenate([np.geomspace(1e-5, 1, 60), np.linspace(1, H, 200)])
    for lam in [1.0, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3, 3e-4, 1e-4]:
        for s in [0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3]:
            for c in [0, 0.01, 0.03, 0.1, 0.3, 1.0]:
                if max(spectral_radius(h, s, lam, c) for h in modes) <= 1.0:
                    return lam, s, c
    return 0.0, 0.0, 0.0


def main() -> int:
    print("(omega dt)^2 up to | largest stable lambda | with s | and c | lag 1/lambda [steps] | lag [1/omega_max]")
    for H in [4, 16, 64, 256]:
        lam, s, c = largest_stable_rate(H)
        print(f"{H:>4} | {lam:g} | {s:g} | {c:g} | {1 / lam:.0f} | {np.sqrt(H) / lam:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.coarse_stability", main))
