"""Naive per-pixel NumPy implementations of the documented formulas.

They follow the docstrings literally (explicit 3-D points, cross products, loops)
and share no code with the library, so agreement on random, non-planar inputs
pins down the vectorised algebra, the border rules and the validity rules.
"""

from __future__ import annotations

import numpy as np

DOWN, UP, LEFT, RIGHT = (0, 1), (0, -1), (-1, 0), (1, 0)
UL, DL, DR, UR = (-1, -1), (-1, 1), (1, 1), (1, -1)
PAPER = [(DOWN, RIGHT), (UP, LEFT), (UL, DL), (DR, UR)]
EXTRA = [(RIGHT, UP), (LEFT, DOWN)]
QUADRANT = [(DOWN, RIGHT), (RIGHT, UP), (UP, LEFT), (LEFT, DOWN)]
OFFSETS_8 = [RIGHT, DOWN, LEFT, UP, DR, DL, UL, UR]
OFFSETS_4 = [RIGHT, DOWN, LEFT, UP]


def _points(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    h, w = depth.shape
    pts = np.zeros((h, w, 3))
    Kinv = np.linalg.inv(K)
    for v in range(h):
        for u in range(w):
            pts[v, u] = depth[v, u] * (Kinv @ np.array([u, v, 1.0]))
    return pts


def _weight(image, v, u, vj, uj, alpha):
    if image is None or alpha == 0:
        return 1.0
    return float(np.exp(-alpha * np.abs(image[:, vj, uj] - image[:, v, u]).mean()))


def _everywhere(depth, valid):
    return np.ones(depth.shape, bool) if valid is None else valid


def depth_to_normal(depth, K, image=None, alpha=0.0, neighbors=8, dilation=1, valid=None):
    """depth (H, W), K (3, 3), image (C, H, W), valid (H, W) -> normals (3, H, W), defined (H, W).

    A hole (``valid`` false) is treated like the outside of the image; undefined normals are 0.
    """
    h, w = depth.shape
    valid = _everywhere(depth, valid)
    pts = _points(depth, K)
    out = np.zeros((3, h, w))
    defined = np.zeros((h, w), bool)

    def inside(v, u, o):
        uj, vj = u + o[0] * dilation, v + o[1] * dilation
        return 0 <= uj < w and 0 <= vj < h and bool(valid[vj, uj])

    for v in range(h):
        for u in range(w):
            if not valid[v, u]:
                continue
            if neighbors == 8:
                complete = [p for p in PAPER if inside(v, u, p[0]) and inside(v, u, p[1])]
                pairs = list(complete)
                if len(complete) < 4:
                    pairs += [p for p in EXTRA if inside(v, u, p[0]) and inside(v, u, p[1])]
            else:
                pairs = [p for p in QUADRANT if inside(v, u, p[0]) and inside(v, u, p[1])]
            n = np.zeros(3)
            for o0, o1 in pairs:
                vecs = []
                for o in (o0, o1):
                    vj, uj = v + o[1] * dilation, u + o[0] * dilation
                    vecs.append(_weight(image, v, u, vj, uj, alpha) * (pts[vj, uj] - pts[v, u]))
                n += np.cross(vecs[0], vecs[1])
            if pairs:
                out[:, v, u] = n / np.linalg.norm(n)
                defined[v, u] = True
    return out, defined


def normal_to_depth(
    depth, normals, K, image=None, alpha=0.0, neighbors=8, dilation=1, max_ratio=2.0, eps=1e-3, valid=None
):
    """depth (H, W), normals (3, H, W) -> refined depth (H, W), weights (K, H, W).

    Holes (``valid`` false) give no candidates and receive none; they are 0 in the output.
    """
    h, w = depth.shape
    valid = _everywhere(depth, valid)
    Kinv = np.linalg.inv(K)
    offsets = OFFSETS_8 if neighbors == 8 else OFFSETS_4
    out = np.where(valid, depth, 0.0)
    weights = np.zeros((len(offsets), h, w))
    for v in range(h):
        for u in range(w):
            if not valid[v, u]:
                continue
            ray_j = Kinv @ np.array([u, v, 1.0])
            num = den = 0.0
            cand_w = []
            for o in offsets:
                ui, vi = u + o[0] * dilation, v + o[1] * dilation
                if not (0 <= ui < w and 0 <= vi < h) or not valid[vi, ui]:
                    cand_w.append(0.0)
                    continue
                n_i = normals[:, vi, ui]
                ray_i = Kinv @ np.array([ui, vi, 1.0])
                denom = n_i @ ray_j
                if abs(denom) <= eps:
                    cand_w.append(0.0)
                    continue
                ratio = (n_i @ ray_i) / denom
                if not (1.0 / max_ratio <= ratio <= max_ratio):
                    cand_w.append(0.0)
                    continue
                wt = _weight(image, v, u, vi, ui, alpha)
                num += wt * depth[vi, ui] * ratio
                den += wt
                cand_w.append(wt)
            if den > 0:
                out[v, u] = num / den
                weights[:, v, u] = np.array(cand_w) / den
    return out, weights


def plane_fit_normal(depth, K, image=None, alpha=0.0, kernel_size=3, valid=None):
    """Weighted total-least-squares plane by SVD -> normals (3, H, W), defined (H, W).

    Window pixels in holes are left out; a hole, or a window whose valid points span
    no plane (fewer than 3, or collinear), has no normal (0).
    """
    h, w = depth.shape
    valid = _everywhere(depth, valid)
    pts = _points(depth, K)
    r = kernel_size // 2
    out = np.zeros((3, h, w))
    defined = np.zeros((h, w), bool)
    Kinv = np.linalg.inv(K)
    for v in range(h):
        for u in range(w):
            if not valid[v, u]:
                continue
            P, W, pixels = [], [], []
            for dv in range(-r, r + 1):
                for du in range(-r, r + 1):
                    vj, uj = v + dv, u + du
                    if 0 <= vj < h and 0 <= uj < w and valid[vj, uj]:
                        P.append(pts[vj, uj])
                        W.append(_weight(image, v, u, vj, uj, alpha))
                        pixels.append((uj, vj, 1.0))
            # Valid pixels on one image line: their points lie in a plane through the camera.
            if np.linalg.matrix_rank(np.array(pixels)) < 3:
                continue
            P, W = np.array(P), np.array(W)
            mean = (W[:, None] * P).sum(0) / W.sum()
            A = np.sqrt(W)[:, None] * (P - mean)
            _, singular, vt = np.linalg.svd(A)
            if singular[1] < 1e-9 * singular[0]:
                continue
            n = vt[-1]
            if n @ (Kinv @ np.array([u, v, 1.0])) > 0:
                n = -n
            out[:, v, u] = n
            defined[v, u] = True
    return out, defined


def brown_conrady(x, y, k):
    """OpenCV's distortion of normalized points, written out (numpy, float64)."""
    k = list(k) + [0.0] * (8 - len(k))
    k1, k2, p1, p2, k3, k4, k5, k6 = k
    r2 = x * x + y * y
    radial = (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3) / (1 + k4 * r2 + k5 * r2**2 + k6 * r2**3)
    return (
        x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
        y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
    )


def inverse_brown_conrady(xd, yd, k):
    """The normalized point that distorts to ``(xd, yd)``: Newton's method with a numerical Jacobian."""
    x, y = xd.copy(), yd.copy()
    h = 1e-7
    for _ in range(30):
        fx, fy = brown_conrady(x, y, k)
        rx, ry = fx - xd, fy - yd
        ax, ay = brown_conrady(x + h, y, k)
        bx, by = brown_conrady(x, y + h, k)
        j11, j21, j12, j22 = (ax - fx) / h, (ay - fy) / h, (bx - fx) / h, (by - fy) / h
        det = j11 * j22 - j12 * j21
        x, y = x - (j22 * rx - j12 * ry) / det, y - (j11 * ry - j21 * rx) / det
    fx, fy = brown_conrady(x, y, k)
    assert max(np.abs(fx - xd).max(), np.abs(fy - yd).max()) < 1e-12
    return x, y
