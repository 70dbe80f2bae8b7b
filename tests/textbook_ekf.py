"""An independent, textbook extended Kalman filter for the thesis's augmented model.

Written out from thesis appendix A with plain numpy, on the *physical* (unscaled)
state ``x = [h, rho_a, theta...]``, without filterpy and without mpdlib. The
model equations (3.3-3.7) and their Jacobians (sections 5.1, 5.2) are typed in
again here from the thesis so that a mistake in ``mpdlib.model.simplified`` cannot hide in
both implementations at once.

Prediction (A.21, A.19; forward Euler, Q_d = Q_c dt, L = I)::

    x^- = x^+ + dt f(x^+, u)
    F   = I + dt df/dx          (df/dx = 0 for this model)
    P^- = F P^+ F^T + Q_c dt

Update (A.20, A.24 and the Joseph form of the covariance update, M = I)::

    K   = P^- H^T (H P^- H^T + R)^-1
    x^+ = x^- + K (y - h(x^-))
    P^+ = (I - K H) P^- (I - K H)^T + K R K^T
"""

import numpy as np

G, RHO_W, H_R, A, D, P0 = 9.81, 1000.0, 2150.0, 0.652, 9220.0, 1.0e5   # thesis table 6.1


def friction_basis(kind, q, breakpoints=None):
    """phi(q) with F(q) = phi(q) . theta, written out for each friction model of chapter 4."""
    if kind == "linear":
        return np.array([q])
    if kind == "affine":
        return np.array([q, 1.0])
    if kind == "quadratic":
        return np.array([q * q, 1.0])
    if kind == "full_quadratic":
        return np.array([q * q, q, 1.0])
    if kind == "piecewise":
        b = np.asarray(breakpoints, float)
        # segment index, clamped so that the end segments extrapolate
        j = 0
        while j < len(b) - 2 and q >= b[j + 1]:
            j += 1
        w = (q - b[j]) / (b[j + 1] - b[j])
        phi = np.zeros(len(b))
        phi[j], phi[j + 1] = 1.0 - w, w
        return phi
    raise KeyError(kind)


class TextbookEKF:
    """Plain-numpy EKF of appendix A on the physical state."""

    def __init__(self, system, friction, x0, P0_std, q_std, sigma_pout, sigma_bhp, dt,
                 breakpoints=None):
        self.system, self.friction, self.bp = system, friction, breakpoints
        self.rho_w = RHO_W if system == "agr" else 0.0   # ORS: air above the mud
        self.x = np.array(x0, dtype=float)
        self.n = self.x.size
        self.P = np.diag(np.asarray(P0_std, float) ** 2)
        self.Qc = np.diag(np.asarray(q_std, float) ** 2)
        self.r = {"pout": sigma_pout ** 2, "bhp": sigma_bhp ** 2}
        self.dt = dt

    # --- model, eqs 3.2-3.7 -------------------------------------------------
    def f(self, x, u):
        q_in, q_out, q_f = u
        dx = np.zeros(self.n)
        dx[0] = (q_in + q_f - q_out) / A      # 3.2 (q_f = 0) / 3.5
        return dx

    def h_pout(self, x):
        h, rho = x[0], x[1]
        return self.rho_w * G * (H_R - h) + rho * G * h + P0          # 3.3 / 3.6

    def h_bhp(self, x, q):
        h, rho = x[0], x[1]
        fr = friction_basis(self.friction, q, self.bp) @ x[2:]
        return self.rho_w * G * (H_R - h) + P0 + rho * G * (D + h - H_R) + fr   # 3.4 / 3.7

    def H_pout(self, x):
        row = np.zeros(self.n)
        row[0], row[1] = (x[1] - self.rho_w) * G, G * x[0]
        return row

    def H_bhp(self, x, q):
        row = np.zeros(self.n)
        row[0], row[1] = (x[1] - self.rho_w) * G, (D + x[0] - H_R) * G
        row[2:] = friction_basis(self.friction, q, self.bp)
        return row

    # --- filter, appendix A -------------------------------------------------
    def predict(self, u):
        F = np.eye(self.n) + self.dt * np.zeros((self.n, self.n))     # df/dx = 0 (section 5.1)
        self.x = self.x + self.dt * self.f(self.x, u)                  # A.21
        self.P = F @ self.P @ F.T + self.Qc * self.dt                  # A.19
        self.P = 0.5 * (self.P + self.P.T)

    def update(self, meas):
        """meas: list of (kind, y, q_in) fused jointly."""
        if not meas:
            return
        H = np.array([self.H_pout(self.x) if k == "pout" else self.H_bhp(self.x, q) for k, _, q in meas])
        hx = np.array([self.h_pout(self.x) if k == "pout" else self.h_bhp(self.x, q) for k, _, q in meas])
        y = np.array([m[1] for m in meas])
        R = np.diag([self.r[k] for k, _, _ in meas])
        S = H @ self.P @ H.T + R
        K = self.P @ H.T @ np.linalg.inv(S)                            # A.20
        self.x = self.x + K @ (y - hx)                                 # A.24
        I_KH = np.eye(self.n) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T                  # Joseph form
        self.P = 0.5 * (self.P + self.P.T)
