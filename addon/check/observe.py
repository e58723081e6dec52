"""The scene's targets in the render: detections in pixels, matched to their ids.

Discs carry no id: they are matched through ``detect.correspondence`` with the camera
model below. It predicts every target from the *approximate* camera (the declared one
perturbed by the scene's ``approximate`` block, never the truth), with a per-target
error bound that follows from how far that approximation may be off; then from the
matches found so far. ArUco markers carry their ids.

Refits, robust throughout:
* fewer than ``DLT_MIN_MATCHES`` matches, or a flat set, or a distorted camera: the
  approximate camera's pose and principal distance (7 parameters, the rest of the IOP as
  declared) by least squares on the collinearity equations with a soft-L1 loss. The
  principal distance enters as the log of its scale, so no step can make it negative; a
  fit that ends with its scale beyond MAX_SCALE_FACTOR, a target it keeps behind the
  camera, or a median residual above DIVERGED_PX has diverged and is not used;
* from ``DLT_MIN_MATCHES`` non-coplanar matches on: the 11-parameter DLT, where it bounds its
  predictions within DLT_TRUSTED_BOUND_PX in the median; otherwise the pose fit too, and
  the one with the tighter bounds predicts (a DLT fitted to part of a field, or to the
  first pass's rough centres, can be off by hundreds of pixels elsewhere);
* where neither fits (too few, degenerate, diverged): the coarse alignment, a plane
  homography taking the approximate camera's prediction onto the matches.
Each fit then rejects a match whose residual exceeds OUTLIER_SIGMAS robust standard
deviations (1.4826 x the median absolute residual), or OUTLIER_FLOOR_PX, whichever is
larger, and fits again without it. A target's error bound is ERR_SIGMAS times its
predicted position's standard deviation (from the fit's covariance) plus ERR_SIGMAS
times the residual RMS plus ERR_FLOOR_PX.

Every prediction also carries the footprints of all declared targets
(``detect.occlusion``): the image of each marker with its quiet zone, of each disc, of
each ChArUco corner's alignment patch and of each board, with their depths, from the
target outlines of ``target_geometry``. The detectors decide from them which target hides
which, for the targets they found and the ones they did not.
"""

import cv2
import numpy as np
from scipy.optimize import least_squares

from .. import target_geometry
from ..core import Eop, Iop, estimate_dlt, project
from ..core.distortion import distort_jacobian, normalized_from_image, remove_distortion
from ..core.dlt import dlt_from_orientation, dlt_matrix, dlt_project, reprojection_jacobian
from ..core.frames import comparator_to_pixel, pixel_to_comparator, project_to_pixels
from ..core.targets import disc_image_ellipses
from ..detect import Detections, detect_aruco, detect_discs
from ..detect.charuco import CORNER_PATCH_SQUARES, detect_charuco, explain_charuco
from ..detect.correspondence import NOT_IMAGED, Model, Prediction
from ..detect.occlusion import Footprints
from ..errors import InputError

DLT_MIN_MATCHES = 12      # the DLT from fewer (11 unknowns) extrapolates poorly
BOUND_MARGIN = 1.5        # the first-order error bound of the approximation, times this
OUTLIER_SIGMAS = 4.0
OUTLIER_FLOOR_PX = 1.0    # detections are good to a few hundredths: 1 px is no detection error
ERR_SIGMAS = 4.0
ERR_FLOOR_PX = 0.5
POSE_STEP = 1e-6          # finite-difference step of the pose parameters (radians, ground units, log scale)
MAX_SCALE_FACTOR = 2.0    # a pose fit whose principal distance ends this far from the approximation's diverged
DIVERGED_PX = 3.0         # ... as has one whose median residual is larger: detections are good to a pixel
# what a fit can fail with on matches that cannot determine it (a singular normal matrix, a
# degenerate or reflected set, an IOP that validation refuses); anything else is a bug and
# propagates to the check's stage handling
FIT_FAILURES = (InputError, np.linalg.LinAlgError)
DLT_TRUSTED_BOUND_PX = 2.0   # a DLT bounding its predictions closer than this (median) needs no pose fit beside it
OUTLINE_POINTS_DISTORTED = 4   # points per marker edge under a lens (it bends the edges)


def approximate_eop(sc) -> Eop:
    """The declared EOP perturbed by the scene's stated amount (never the exact truth):
    each angle by +-angle_deg, the centre by ``position`` along a random direction."""
    rng = np.random.default_rng(sc.approx_seed)
    signs = rng.choice([-1.0, 1.0], 3)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    e = sc.eop
    a = np.radians(sc.approx_angle_deg) * signs
    c = e.centre + sc.approx_position * d
    return Eop(*c.tolist(), e.omega_rad + a[0], e.phi_rad + a[1], e.kappa_rad + a[2])


def approximate_iop(sc) -> Iop:
    """The declared IOP with cx and cy off by the scene's ``focal_fraction`` (its sign drawn
    after the EOP's perturbation, so adding it changes nothing else)."""
    rng = np.random.default_rng([sc.approx_seed, 1])
    f = 1.0 + sc.approx_focal_fraction * rng.choice([-1.0, 1.0])
    i = sc.iop
    return Iop(i.xp, i.yp, i.cx * f, i.cy * f, i.alpha)


def _with_scale(iop, s):
    return Iop(iop.xp, iop.yp, iop.cx * s, iop.cy * s, iop.alpha)


def _pose_vector(eop, s=1.0):
    """The pose fit's parameters: the three angles, the centre, and the log of the
    principal distance's scale (so every value of it is a positive scale)."""
    return np.array([eop.omega_rad, eop.phi_rad, eop.kappa_rad, eop.X0, eop.Y0, eop.Z0, np.log(s)])


def _pose(v):
    return Eop(v[3], v[4], v[5], v[0], v[1], v[2]), float(np.exp(v[6]))


class CameraModel(Model):
    """Predictions of the scene's targets for the detectors (module docstring)."""

    min_matches = 4

    def __init__(self, sc, eop0=None, iop0=None):
        self.sc = sc
        self.eop0 = approximate_eop(sc) if eop0 is None else eop0
        self.iop0 = approximate_iop(sc) if iop0 is None else iop0
        self.index = {pid: k for k, pid in enumerate(sc.ids)}
        self.normals = sc.target_normals()
        self.notes = []           # what went wrong in a fit, and what stood in (the report's notes)
        self._outlines()

    def _outlines(self):
        """The ground outlines the footprints are projected from (``target_geometry``)."""
        sc = self.sc
        per_edge = 1 if sc.dist is None else OUTLINE_POINTS_DISTORTED
        if sc.target_kind == "charuco":
            self.outline, self.target_object = target_geometry.corner_windows(sc, CORNER_PATCH_SQUARES, per_edge)
            self.object_outline = target_geometry.board_outlines(sc, per_edge)
            self.object_names = [f"board {k}" for k in range(len(sc.boards))]
        else:
            self.outline = target_geometry.target_outlines(sc, per_edge)
            self.object_outline, self.target_object = None, None
            what = "marker" if sc.target_kind == "aruco" else "target"
            self.object_names = [f"{what} {pid}" for pid in sc.ids]

    # -- pixels of a camera
    def _px(self, xy):
        sc = self.sc
        return comparator_to_pixel(xy, sc.width_px, sc.height_px, sc.pitch_mm)

    def _uv_pose(self, v, X=None):
        eop, s = _pose(v)
        sc = self.sc
        X = sc.points if X is None else X
        return project_to_pixels(X, _with_scale(self.iop0, s), eop, sc.width_px, sc.height_px, sc.pitch_mm,
                                 sc.dist).uv

    def _pose_projector(self, v):
        """X (M, 3) -> (pixels (M, 2), depth along the optical axis (M,)) of the pose ``v``."""
        eop, _ = _pose(v)

        def project_depth(X):
            return self._uv_pose(v, X), -(X - eop.centre) @ eop.R_image_to_ground[:, 2]
        return project_depth

    def _dlt_projector(self, L, sign):
        """The same for a DLT: its denominator is the depth times a constant (times
        ``sign``, which makes it positive in front)."""
        P = dlt_matrix(L)

        def project_depth(X):
            w = sign * (X @ P[2, :3] + P[2, 3])
            uv = np.full((len(X), 2), np.nan)
            uv[w > 0] = self._px(dlt_project(L, X[w > 0]))
            return uv, w
        return project_depth

    def _footprints(self, project_depth, err_px):
        """Every target's and object's footprint (``detect.occlusion.Footprints``) under a
        camera ``project_depth``, with the targets' error bounds ``err_px`` (N,)."""
        def image(outline):
            n, k = outline.shape[:2]
            uv, z = project_depth(outline.reshape(-1, 3))
            uv, z = uv.reshape(n, k, 2), z.reshape(n, k)
            bad = ~(np.isfinite(uv).all(axis=(1, 2)) & (z > 0).all(axis=1))
            uv[bad] = np.nan
            return uv, z
        # a bound a fit could not compute (near a lens's fold) is the widest it could
        err = np.asarray(err_px, float)
        err = np.where(np.isfinite(err), err, np.max(err[np.isfinite(err)], initial=0.0))
        uv, z = image(self.outline)
        if self.object_outline is None:
            return Footprints.of_targets(uv, z, err, self.object_names)
        ouv, oz = image(self.object_outline)
        oerr = np.array([err[self.target_object == b].max(initial=0.0) for b in range(len(ouv))])
        return Footprints(uv, z, ouv, oz, self.target_object, self.object_names, err, oerr)

    def footprints_at(self, eop, err_px=0.0):
        """The footprints under the camera ``eop`` with the model's IOP and the declared
        distortion, every bound ``err_px`` (the truth's, for a benchmark: 0)."""
        err = np.broadcast_to(np.asarray(err_px, float), (len(self.sc.ids),)).copy()
        return self._footprints(self._pose_projector(_pose_vector(eop)), err)

    def _shape(self, L, iop=None, eop=None):
        """(semi-major, semi-minor axis) in px of every target's image under L; for a
        distorted camera (iop, eop and the declared distortion) both scaled by the square
        root of the distortion's local area factor, so the predicted area holds to first
        order (the shape's orientation is not kept)."""
        _, ax = disc_image_ellipses(L, self.sc.points, self.normals, self.sc.target_size / 2)
        ax = ax / self.sc.pitch_mm
        if self.sc.dist is not None and iop is not None:
            proj = project(self.sc.points, iop, eop)
            xn = normalized_from_image(np.where(proj.in_front[:, None], proj.xy, 0.0), iop)
            J = distort_jacobian(xn, self.sc.dist)
            area = np.abs(J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0])
            ax = ax * np.sqrt(area)[:, None]
        return ax[:, 0], ax[:, 1]

    # -- the first prediction
    def _approximate(self):
        sc = self.sc
        v0 = _pose_vector(self.eop0)
        uv = self._uv_pose(v0)
        bounds = np.array([np.radians(sc.approx_angle_deg)] * 3 + [sc.approx_position] * 3
                          + [sc.approx_focal_fraction])
        J = self._jacobian(v0)                                      # (N, 2, 7)
        # a target behind the camera or beyond the lens's fold has no image (NaN): no
        # bound either; the correspondence lists it as not imaged
        J = np.where(np.isfinite(J).all(axis=(1, 2))[:, None, None], J, 0.0)
        angle = np.abs(J[:, :, :3]).sum(axis=2) * bounds[0]         # each angle off by up to a
        position = np.linalg.norm(J[:, :, 3:6], ord=2, axis=(1, 2)) * bounds[3]  # |dX0| <= p
        focal = np.abs(J[:, :, 6]) * bounds[6]                      # d/d(log s): a relative change
        err = BOUND_MARGIN * (np.linalg.norm(angle + focal, axis=1) + position) + ERR_FLOOR_PX
        eop, s = _pose(v0)
        r, minor = self._shape(dlt_from_orientation(_with_scale(self.iop0, s), eop), _with_scale(self.iop0, s), eop)
        return Prediction(uv, err, r, minor, source="the approximate camera",
                          footprints=self._footprints(self._pose_projector(v0), err))

    def _jacobian(self, v, X=None):
        base = self._uv_pose(v, X)
        J = np.empty(base.shape + (7,))
        for j in range(7):
            dv = v.copy()
            dv[j] += POSE_STEP
            J[:, :, j] = (self._uv_pose(dv, X) - base) / POSE_STEP
        return J

    def predict(self, ids, uv):
        if len(ids) == 0:
            return self._approximate()
        k = np.array([self.index[i] for i in ids])
        uv = np.asarray(uv, float)
        preds = []
        # the DLT has no lens distortion: a distorted camera keeps the pose fit, which
        # projects through the declared distortion
        if len(ids) >= DLT_MIN_MATCHES and self.sc.dist is None:
            dlt = self._try("the DLT fit", self._fit_dlt, ids, k, uv)
            if dlt is not None and _median_bound(dlt) <= DLT_TRUSTED_BOUND_PX:
                return dlt
            preds.append(dlt)
        preds.append(self._try("the pose fit", self._fit_pose, ids, k, uv))
        preds = [p for p in preds if p is not None]
        if preds:
            # the tighter of the two: the DLT's 11 parameters, fitted to matches that cover
            # part of a field or to first-pass centres, can bound its predictions by hundreds
            # of pixels where the pose's 7 (its IOP declared) hold them to a few
            return min(preds, key=_median_bound)
        return self._try("the coarse alignment", self._fit_homography, ids, k, uv)

    def _try(self, name, fit, ids, k, uv):
        """``fit(ids, k, uv)``, or None (noted) where it fails on these matches."""
        try:
            return fit(ids, k, uv)
        except FIT_FAILURES as exc:
            self._note(f"{name} to {len(ids)} matches failed ({type(exc).__name__}: {exc})")
            return None

    def _note(self, text):
        if text not in self.notes:
            self.notes.append(text)

    # -- refits
    @staticmethod
    def _outliers(res_px):
        r = np.linalg.norm(res_px, axis=1)
        sigma = 1.4826 * np.median(r)
        return r > max(OUTLIER_SIGMAS * sigma, OUTLIER_FLOOR_PX)

    def _fit_pose(self, ids, k, uv):
        if len(k) < self.min_matches:
            return None
        X = self.sc.points[k]
        keep = np.ones(len(k), bool)
        v = _pose_vector(self.eop0)
        for _ in range(3):
            def residuals(p, keep=keep):
                # a target the trial pose puts behind the camera: a large, finite residual
                return np.nan_to_num((self._uv_pose(p, X[keep]) - uv[keep]).ravel(), nan=1e6)
            sol = least_squares(residuals, v, loss="soft_l1", f_scale=1.0, x_scale="jac")
            if not np.all(np.isfinite(sol.x)):
                return None
            v = sol.x
            res = self._uv_pose(v, X) - uv
            bad = self._outliers(np.nan_to_num(res, nan=1e6)) & keep
            if not bad.any():
                break
            keep &= ~bad
            if keep.sum() < self.min_matches:
                return None
        res = (self._uv_pose(v, X) - uv)[keep]
        why = self._diverged(v, res)
        if why:
            self._note(f"the pose fit to {int(keep.sum())} matches diverged ({why})")
            return None
        dof = max(1, 2 * keep.sum() - 7)
        rms = float(np.sqrt((res ** 2).sum() / dof))
        Jm = self._jacobian(v, X[keep]).reshape(-1, 7)
        cov = rms ** 2 * np.linalg.inv(Jm.T @ Jm)
        Jall = self._jacobian(v)
        sd = np.sqrt(np.einsum("nij,jk,nik->n", Jall, cov, Jall))
        eop, s = _pose(v)
        r, minor = self._shape(dlt_from_orientation(_with_scale(self.iop0, s), eop), _with_scale(self.iop0, s), eop)
        uv_all = self._uv_pose(v)
        err = ERR_SIGMAS * (sd + rms) + ERR_FLOOR_PX
        return Prediction(uv_all, err, r, minor,
                          outliers=tuple(i for i, b in zip(ids, keep) if not b),
                          source=f"the camera's pose and principal distance from {int(keep.sum())} matches",
                          footprints=self._footprints(self._pose_projector(v), err))

    @staticmethod
    def _diverged(v, res):
        """Why a pose fit's end is no camera of these matches (module docstring), or ''."""
        s = float(np.exp(v[6]))
        if not 1 / MAX_SCALE_FACTOR <= s <= MAX_SCALE_FACTOR:
            return f"principal distance scaled by {s:.3g}"
        if not np.isfinite(res).all():
            return "it puts matched targets behind the camera"
        med = float(np.median(np.linalg.norm(res, axis=1)))
        if med > DIVERGED_PX:
            return f"median residual {med:.1f} px"
        return ""

    def _fit_dlt(self, ids, k, uv):
        sc = self.sc
        X = sc.points[k]
        xy = pixel_to_comparator(uv, sc.width_px, sc.height_px, sc.pitch_mm)
        keep = np.ones(len(k), bool)
        for _ in range(3):
            try:
                est = estimate_dlt(X[keep], xy[keep], method="normalized")
            except InputError:
                return None
            res = (dlt_project(est.L, X) - xy) / sc.pitch_mm
            bad = self._outliers(res) & keep
            if not bad.any():
                break
            keep &= ~bad
            if keep.sum() < DLT_MIN_MATCHES:
                return None
        P = dlt_matrix(est.L)
        sign = float(np.sign(np.median(X[keep] @ P[2, :3] + P[2, 3])))
        project_depth = self._dlt_projector(est.L, sign)
        uv_all, _ = project_depth(sc.points)
        J = reprojection_jacobian(est.L, sc.points).reshape(len(sc.points), 2, 11)
        sd = np.sqrt(np.einsum("nij,jk,nik->n", J, est.cov, J)) / sc.pitch_mm
        rms = est.sigma0 / sc.pitch_mm
        r, minor = self._shape(est.L)
        err = ERR_SIGMAS * (sd + rms) + ERR_FLOOR_PX
        return Prediction(uv_all, err, r, minor,
                          outliers=tuple(i for i, b in zip(ids, keep) if not b),
                          source=f"the DLT of {int(keep.sum())} matches",
                          footprints=self._footprints(project_depth, err))

    def _fit_homography(self, ids, k, uv):
        """The coarse alignment: the approximate prediction (footprints included) taken onto
        the matches by the least-squares plane homography. It explains a rough camera's
        angles and position, not the field's parallax: its largest residual is added to
        the bound."""
        first = self._approximate()
        src = first.uv[k]
        ok = np.isfinite(src).all(axis=1) & np.isfinite(uv).all(axis=1)
        if ok.sum() < self.min_matches:
            return None
        H, _ = cv2.findHomography(src[ok], uv[ok], 0)
        if H is None or not np.isfinite(H).all():
            return None

        def apply(p):
            p = np.asarray(p, float)
            q = np.concatenate([p.reshape(-1, 2), np.ones((p.size // 2, 1))], axis=1) @ H.T
            return (q[:, :2] / q[:, 2:]).reshape(p.shape)
        res = np.linalg.norm(apply(src[ok]) - uv[ok], axis=1)
        rms = float(np.sqrt((res ** 2).sum() / max(1, 2 * ok.sum() - 8)))
        bound = ERR_SIGMAS * rms + ERR_FLOOR_PX + float(res.max())
        err = np.full(len(first.uv), bound)
        fp = first.footprints
        fp = Footprints(apply(fp.target_px), fp.target_depth, apply(fp.object_px), fp.object_depth, fp.target_object,
                        fp.object_names, err, np.full(len(fp.object_px), bound))
        source = f"the coarse alignment of the approximate camera to {int(ok.sum())} matches"
        self._note(f"predictions from {source}")
        return Prediction(apply(first.uv), err, first.radius_px, first.minor_px, source=source, footprints=fp)


def _median_bound(pred):
    return float(np.median(pred.err_px[np.isfinite(pred.err_px)]))


def detect_targets(sc, img):
    """(Detections in pixels of the scene's targets in ``img``, the last Prediction or
    None). Every declared target that is not used is listed with its reason."""
    model = CameraModel(sc)
    if sc.target_kind == "disc":
        # a printed dot lies on its black ring, on a background with bright patches of its own
        det, pred = detect_discs(img, sc.ids, model, dark_surround=sc.material == "printed")
    else:
        if sc.target_kind == "aruco":
            # a printed marker's quiet zone lies on the scene's background, not on the black world
            det = detect_aruco(img, sc.dictionary, sc.ids, model, black_surround=sc.material != "printed")
        else:
            det = detect_charuco(img, sc.boards, sc.dictionary, sc.ids, undistort=_declared_undistortion(sc))
        # the camera of what was found: it explains the corners not used, and the overlay
        # marks every target not used where it puts it
        pred = model.predict(det.ids, det.uv) if len(det.ids) >= model.min_matches else None
        if sc.target_kind == "charuco":
            det = explain_charuco(det, sc.ids, pred, img.shape)
        pred = model.predict([], np.zeros((0, 2))) if pred is None else pred
    det.notes.extend(model.notes)
    return det, pred


def _declared_undistortion(sc):
    """For a distorted camera: pixels -> undistorted pixels through the approximate IOP and
    the declared distortion (what a user knows of the lens; never the truth). None without
    distortion."""
    if sc.dist is None:
        return None
    iop0 = approximate_iop(sc)

    def undistort(uv):
        xy = pixel_to_comparator(np.asarray(uv, float), sc.width_px, sc.height_px, sc.pitch_mm)
        return comparator_to_pixel(remove_distortion(xy, iop0, sc.dist), sc.width_px, sc.height_px, sc.pitch_mm)
    return undistort


def true_projections(sc, iop, eop, dist=None) -> Detections:
    """Every target at its true projection, through the lens distortion ``dist`` (the
    noise-free loop)."""
    proj = project_to_pixels(sc.points, iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, dist)
    imaged = np.isfinite(proj.uv[:, 0])        # not behind the camera, not beyond the lens's fold
    det = Detections(
        [i for i, ok in zip(sc.ids, imaged) if ok], proj.uv[imaged])
    det.excluded = {i: NOT_IMAGED for i, ok in zip(sc.ids, imaged) if not ok}
    return det
