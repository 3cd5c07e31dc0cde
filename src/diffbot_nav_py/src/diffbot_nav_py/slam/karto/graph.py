"""The pose graph and its sparse least-squares optimisation (no ROS).

Nodes are robot poses (x, y, yaw) in the map frame; an edge (i, j) says "node j seen from node
i is at ``z``" (``relative(x_i, x_j)``) with an information matrix (inverse covariance).
:meth:`PoseGraph.optimize` minimises Σ ρ(|L_e (relative(x_i, x_j) ⊖ z_e)|²) over every node but
the first (held fixed: it anchors the map frame), where L_e is the Cholesky factor of the
information (whitened residuals) and ρ is the Huber loss (quadratic up to ``huber`` whitened
units, linear beyond; per residual component): an edge that disagrees with the rest by many
standard deviations pulls with a bounded force instead of bending the whole map, while the
sequential edges, which agree to within their noise, stay in the quadratic part. It runs :func:`scipy.optimize.least_squares` (trust-region reflective, lsmr on the
sparse Jacobian of analytic 3x6 blocks per edge) in two stages. First plain least squares from
the current poses (convex enough to close a loop after a large drift, which a robust loss started
from the drifted poses would refuse as an outlier); while the loop edge with the largest
whitened residual exceeds ``gate`` it is switched off (:attr:`Edge.active`) and the solve
repeated from the same start (a wrong closure contradicted by the rest of the graph is dropped).
Then the Huber polish from that solution.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

import numpy as np
from scipy import optimize, sparse

from diffbot_base.geometry import relative, wrap_angle

__all__ = ["Edge", "PoseGraph"]


@dataclass
class Edge:
    i: int
    j: int
    z: np.ndarray               # (3,) measured pose of j in i's frame
    information: np.ndarray     # (3, 3)
    loop: bool = False          # loop closure (robust loss, may be switched off)
    active: bool = True
    sqrt_info: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.z = np.asarray(self.z, float).reshape(3)
        info = 0.5 * (np.asarray(self.information, float) + np.asarray(self.information, float).T)
        self.information = info
        self.sqrt_info = np.linalg.cholesky(info).T      # L^T L = info: r = L^T e whitens


class PoseGraph:
    def __init__(self) -> None:
        self.poses = np.zeros((0, 3))
        self.edges: List[Edge] = []

    def __len__(self) -> int:
        return len(self.poses)

    def add_node(self, pose) -> int:
        self.poses = np.vstack([self.poses, np.asarray(pose, float).reshape(1, 3)])
        return len(self.poses) - 1

    def add_edge(self, i: int, j: int, z, covariance, loop: bool = False) -> Edge:
        if not (0 <= i < len(self) and 0 <= j < len(self)) or i == j:
            raise ValueError(f"edge ({i}, {j}) between unknown or equal nodes ({len(self)} nodes)")
        cov = np.asarray(covariance, float)
        if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
            raise ValueError("edge covariance must be a finite 3x3 matrix")
        edge = Edge(i, j, z, np.linalg.inv(cov + 1e-12 * np.eye(3)), loop)
        self.edges.append(edge)
        return edge

    # residuals ---------------------------------------------------------------------------
    def _arrays(self, edges):
        i = np.array([e.i for e in edges], dtype=np.intp)
        j = np.array([e.j for e in edges], dtype=np.intp)
        z = np.array([e.z for e in edges]).reshape(-1, 3)
        L = np.array([e.sqrt_info for e in edges]).reshape(-1, 3, 3)
        return i, j, z, L

    @staticmethod
    def _errors(poses, i, j, z):
        e = relative(poses[i], poses[j]) - z
        e[:, 2] = wrap_angle(e[:, 2])
        return e

    def residuals(self, edges=None) -> np.ndarray:
        """Whitened residual norms of the edges (default: all) at the current poses."""
        edges = self.edges if edges is None else edges
        if not edges:
            return np.zeros(0)
        i, j, z, L = self._arrays(edges)
        r = np.einsum("eab,eb->ea", L, self._errors(self.poses, i, j, z))
        return np.linalg.norm(r, axis=1)

    def optimize(self, huber: float = 3.0, gate: float = 5.0, max_nfev: int = 50) -> dict:
        """Optimise the poses in place (see the module docstring); returns a summary."""
        n = len(self)
        summary = dict(nodes=n, edges=len(self.edges), dropped=0, cost=0.0)
        if n < 2 or not self.edges:
            return summary
        start = self.poses.copy()
        for _ in range(5):
            edges = [e for e in self.edges if e.active]
            self.poses = start.copy()
            summary["cost"] = self._solve(edges, None, max_nfev)
            loops = [e for e in edges if e.loop]
            if not loops:
                break
            res = self.residuals(loops)
            if res.max() <= gate:
                break
            loops[int(np.argmax(res))].active = False   # one at a time: the worst bent the others
            summary["dropped"] += 1
        if huber is not None and huber > 0:
            summary["cost"] = self._solve([e for e in self.edges if e.active], huber, max_nfev)
        return summary

    def _solve(self, edges, huber: float, max_nfev: int) -> float:
        n = len(self)
        i, j, z, L = self._arrays(edges)
        m = len(edges)
        fixed = self.poses[0].copy()

        def unpack(u):
            return np.vstack([fixed, u.reshape(n - 1, 3)])

        def fun(u):
            return np.einsum("eab,eb->ea", L, self._errors(unpack(u), i, j, z)).ravel()

        rows = np.repeat(np.arange(3 * m)[:, None], 6, axis=1)    # (3m, 6): 6 columns per row
        def jac(u):
            poses = unpack(u)
            xi, xj = poses[i], poses[j]
            c, s = np.cos(xi[:, 2]), np.sin(xi[:, 2])
            dx, dy = xj[:, 0] - xi[:, 0], xj[:, 1] - xi[:, 1]
            # d relative / d x_i (3x3) and d x_j (3x3), relative = R_i^T (t_j - t_i), yaw_j - yaw_i
            Ji = np.zeros((m, 3, 3))
            Jj = np.zeros((m, 3, 3))
            Ji[:, 0, 0], Ji[:, 0, 1] = -c, -s
            Ji[:, 1, 0], Ji[:, 1, 1] = s, -c
            Ji[:, 0, 2] = -s * dx + c * dy
            Ji[:, 1, 2] = -c * dx - s * dy
            Ji[:, 2, 2] = -1.0
            Jj[:, 0, 0], Jj[:, 0, 1] = c, s
            Jj[:, 1, 0], Jj[:, 1, 1] = -s, c
            Jj[:, 2, 2] = 1.0
            Bi = np.einsum("eab,ebc->eac", L, Ji)
            Bj = np.einsum("eab,ebc->eac", L, Jj)
            vals = np.concatenate([Bi, Bj], axis=2).reshape(3 * m, 6)
            cols = np.concatenate([np.repeat(3 * (i - 1), 3)[:, None] + np.arange(3)[None, :],
                                   np.repeat(3 * (j - 1), 3)[:, None] + np.arange(3)[None, :]], axis=1)
            keep = cols >= 0                          # node 0 is fixed: no column
            return sparse.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(3 * m, 3 * (n - 1)))

        u0 = self.poses[1:].ravel().copy()
        result = optimize.least_squares(fun, u0, jac=jac, method="trf", tr_solver="lsmr",
                                        x_scale="jac", loss="huber" if huber else "linear",
                                        f_scale=huber or 1.0, max_nfev=max_nfev, xtol=1e-8, ftol=1e-8)
        poses = unpack(result.x)
        poses[:, 2] = wrap_angle(poses[:, 2])
        self.poses = poses
        return float(result.cost)
