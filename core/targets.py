"""Images of circular targets: the eccentricity of a disc's centroid.

A disc of radius r, centre C and unit normal n images, under a projection P (3, 4), as an
ellipse whose centre is not the image of C (the eccentricity error: it grows with
(r/d)^2 and the viewing angle). In plane coordinates (s, t) with X = C + s a + t b
(a, b orthonormal, perpendicular to n) the circle is the conic Q = diag(1, 1, -r^2); the
plane-to-image homography is H = P [a b C; 0 0 1], the image conic Q' = H^-T Q H^-1, and
the ellipse centre is -A^-1 q for Q' = [[A, q], [q^T, w]]. The centroid of a uniformly
bright filled ellipse is its centre.
"""

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_points
from .dlt import dlt_matrix, dlt_project


def _image_conics(L: ArrayLike, centres: ArrayLike, normals: ArrayLike, radius: float):
    """The image conics (3, 3) of the discs, one at a time."""
    P = dlt_matrix(L)
    C = as_points(centres, 3, "disc centres")
    n = as_points(normals, 3, "disc normals")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    a = np.cross(n, helper)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(n, a)
    Q = np.diag([1.0, 1.0, -radius ** 2])
    for i in range(len(C)):
        H = P @ np.array([[*a[i], 0.0], [*b[i], 0.0], [*C[i], 1.0]]).T
        Hi = np.linalg.inv(H)
        yield Hi.T @ Q @ Hi


def disc_image_centres(L: ArrayLike, centres: ArrayLike, normals: ArrayLike, radius: float) -> np.ndarray:
    """Ellipse centres (N, 2) of discs (centres (N, 3), normals (N, 3), radius) under L (11,)."""
    return np.array([-np.linalg.solve(Qi[:2, :2], Qi[:2, 2])
                     for Qi in _image_conics(L, centres, normals, radius)]).reshape(-1, 2)


def disc_image_ellipses(L: ArrayLike, centres: ArrayLike, normals: ArrayLike,
                        radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The discs' image ellipses: centres (N, 2) and semi-axes (N, 2), major first, in
    image units. For the conic [[A, q], [q^T, w]] the centre is c = -A^-1 q and
    (x - c)^T A (x - c) = q^T A^-1 q - w = k, so the semi-axes are sqrt(k / eig(A)). A disc
    whose image is no ellipse (it crosses the camera's principal plane) gets NaN."""
    out_c, out_ax = [], []
    for Qi in _image_conics(L, centres, normals, radius):
        A, q = Qi[:2, :2], Qi[:2, 2]
        c = -np.linalg.solve(A, q)
        k = q @ np.linalg.solve(A, q) - Qi[2, 2]
        lam = np.linalg.eigvalsh(A)
        ratio = k / lam
        ax = np.sqrt(ratio[::-1]) if np.all(ratio > 0) else np.full(2, np.nan)
        out_c.append(c)
        out_ax.append(np.sort(ax)[::-1])
    return np.array(out_c).reshape(-1, 2), np.array(out_ax).reshape(-1, 2)


def eccentricity(L: ArrayLike, centres: ArrayLike, normals: ArrayLike, radius: float) -> np.ndarray:
    """Ellipse centre minus the image of the disc centre, (N, 2), in image units."""
    return disc_image_centres(L, centres, normals, radius) - dlt_project(L, centres)
