"""Target models: what the tracker looks for in one image, with features in a fixed, documented order.

Each model has ``feature_names`` (the order of the published features, matching the set-point) and
``detect(grey) -> (pixels Nx2 with NaN rows for features not seen)``.

- ``aruco``: the four corners of one ArUco/AprilTag marker, in OpenCV's order (top-left, top-right,
  bottom-right, bottom-left in the marker's own frame), sub-pixel refined;
- ``round_part``: the paper's assembly part (Fig. 10): centre hole first, then the largest ring hole (it
  marks the part's orientation), then the other ring holes counter-clockwise as seen in the image;
  sub-pixel centroids of the holes' darkness;
- ``blob``: the centroid of the largest blob within an HSV colour range (one feature).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ibvs_core.errors import IbvsInputError


class TargetConfigError(IbvsInputError):
    """A target model's parameters are invalid (unknown dictionary, empty colour range, ...)."""


EDGE_SAMPLES = 24
EDGE_STEP = 0.25
EDGE_WINDOW = 6
DISC_RIM_PX = 1.4
EDGE_FRACTIONS = np.linspace(0.15, 0.85, EDGE_SAMPLES)
NEXT_CORNER = [1, 2, 3, 0]
PREVIOUS_CORNER = [3, 0, 1, 2]


@functools.lru_cache(maxsize=8)
def _edge_offsets(reach: float) -> np.ndarray:
    """Sample offsets along an edge's normal, -reach..reach in EDGE_STEP (px)."""
    return np.arange(-reach, reach + EDGE_STEP / 2, EDGE_STEP)


def refine_quad_corners(grey: np.ndarray, corners: np.ndarray, reach: float = 3.0) -> np.ndarray:
    """Corners of a dark quadrilateral as intersections of lines fitted to its four edges.

    OpenCV's corner refinement treats a marker corner like a chessboard saddle and is biased by ~1 px on
    the marker's L-shaped outer corners; edges measured along their normals and intersected are not. Each
    edge point is the centroid of the intensity gradient's part above half its peak, within
    ``EDGE_WINDOW`` samples of the peak (24 points per edge, profiles sampled in one ``remap``): on a
    blurred or area-sampled edge, as a real camera gives, the linearly interpolated profile's gradient is
    flat across each pixel, so its peak alone only tells which pixel the edge is in (~0.4 px RMS on a
    blurred square, 0.1 px with the centroid). Returns the input corners where an edge cannot be measured.
    """
    starts, ends = corners, corners[NEXT_CORNER]
    spans = ends - starts
    directions = spans / np.sqrt(np.einsum("ij,ij->i", spans, spans))[:, None]
    normals = np.empty_like(directions)
    normals[:, 0], normals[:, 1] = -directions[:, 1], directions[:, 0]
    offsets = _edge_offsets(reach)
    bases = starts[:, None, :] + EDGE_FRACTIONS[None, :, None] * spans[:, None, :]
    samples = (bases[:, :, None, :] + offsets[None, None, :, None] * normals[:, None, None, :]).astype(np.float32)
    profiles = cv2.remap(grey.astype(np.float32), samples[..., 0].reshape(1, -1), samples[..., 1].reshape(1, -1),
                         cv2.INTER_LINEAR).reshape(4, EDGE_SAMPLES, offsets.size)
    gradient = np.empty_like(profiles)
    gradient[..., 1:-1] = (profiles[..., 2:] - profiles[..., :-2]) / 2.0
    gradient[..., 0], gradient[..., -1] = profiles[..., 1] - profiles[..., 0], profiles[..., -1] - profiles[..., -2]
    np.abs(gradient, out=gradient)
    peak_index = np.argmax(gradient, axis=2)
    peak = np.take_along_axis(gradient, peak_index[..., None], axis=2)
    window = np.abs(np.arange(offsets.size) - peak_index[..., None]) <= EDGE_WINDOW
    weights = np.where(window, np.clip(gradient - 0.5 * peak, 0.0, None), 0.0)
    total = weights.sum(axis=2)
    usable = (peak[..., 0] >= 8.0) & (total > 0.0)
    offset = (weights * offsets).sum(axis=2) / np.where(usable, total, 1.0)
    positions = bases + offset[..., None] * normals[:, None, :]
    points, directions = np.empty((4, 2)), np.empty((4, 2))
    for edge in range(4):
        edge_points = positions[edge][usable[edge]]
        if len(edge_points) < 8:
            return corners
        vx, vy, x0, y0 = cv2.fitLine(edge_points.astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        points[edge], directions[edge] = (x0, y0), (vx, vy)
    p1, d1, p2, d2 = points[PREVIOUS_CORNER], directions[PREVIOUS_CORNER], points, directions
    denominator = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    if np.abs(denominator).min() < 1e-9:
        return corners
    between = p2 - p1
    refined = p1 + ((between[:, 0] * d2[:, 1] - between[:, 1] * d2[:, 0]) / denominator)[:, None] * d1
    if np.abs(refined - corners).max() > reach:
        return corners
    return refined


@dataclass
class ArucoTarget:
    """Corners of the marker ``marker_id`` of ``dictionary``."""

    dictionary: str = "DICT_4X4_50"
    marker_id: int = 0
    feature_names: tuple[str, ...] = ("corner_0", "corner_1", "corner_2", "corner_3")

    def __post_init__(self) -> None:
        if not hasattr(cv2.aruco, self.dictionary):
            raise TargetConfigError(f"unknown ArUco/AprilTag dictionary {self.dictionary!r}")
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary)), parameters)

    def detect(self, grey: np.ndarray, bgr: np.ndarray | None = None) -> np.ndarray:
        """4x2 corner pixels (NaN when the marker is not found); the colour image is not needed."""
        corners, ids, _ = self._detector.detectMarkers(grey)
        if ids is not None:
            for marker_corners, marker_id in zip(corners, ids.ravel()):
                if marker_id == self.marker_id:
                    return refine_quad_corners(grey, marker_corners.reshape(4, 2).astype(float))
        return np.full((4, 2), np.nan)


@dataclass
class RoundPartTarget:
    """Dark holes in a light round part: a centre hole and ``ring_holes`` holes around it.

    Holes are pixels ``contrast`` grey levels darker than the mean of their ``block_size`` neighbourhood
    (adaptive threshold: robust to the part's shading and to the table's brightness).
    """

    ring_holes: int = 4
    block_size: int = 51
    contrast: float = 25.0
    min_hole_area: float = 12.0
    max_hole_area: float = 5000.0
    feature_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.ring_holes < 3:
            raise TargetConfigError("round_part needs at least 3 ring holes")
        if self.block_size < 3 or self.block_size % 2 == 0:
            raise TargetConfigError(f"round_part block_size must be odd and >= 3, got {self.block_size}")
        self.feature_names = ("centre",) + tuple(f"hole_{k}" for k in range(self.ring_holes))

    def detect(self, grey: np.ndarray, bgr: np.ndarray | None = None) -> np.ndarray:
        """(1 + ring_holes)x2 hole centres (all NaN unless the whole pattern is found); grey only."""
        missing = np.full((1 + self.ring_holes, 2), np.nan)
        blurred = cv2.GaussianBlur(grey, (3, 3), 0)
        dark = cv2.adaptiveThreshold(blurred, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                                     self.block_size, self.contrast)
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(dark)
        height, width = grey.shape[:2]
        holes = [(i, stats[i, cv2.CC_STAT_AREA]) for i in range(1, count)
                 if self.min_hole_area <= stats[i, cv2.CC_STAT_AREA] <= self.max_hole_area
                 and stats[i, cv2.CC_STAT_LEFT] > 0 and stats[i, cv2.CC_STAT_TOP] > 0
                 and stats[i, cv2.CC_STAT_LEFT] + stats[i, cv2.CC_STAT_WIDTH] < width
                 and stats[i, cv2.CC_STAT_TOP] + stats[i, cv2.CC_STAT_HEIGHT] < height
                 and self._round(stats[i])]
        if len(holes) < 1 + self.ring_holes:
            return missing
        centres = np.array([centroids[i] for i, _ in holes])
        areas = np.array([a for _, a in holes], dtype=float)
        best = self._best_pattern(centres, areas)
        if best is None:
            return missing
        return np.array([self._centroid(grey, centres[i], areas[i]) for i in best])

    @staticmethod
    def _round(stat: np.ndarray) -> bool:
        """A disc fills about pi/4 of its bounding box; more when pixelated, because the box can be up to
        ``DISC_RIM_PX`` narrower than the disc (a point-sampled disc 18.8 px across can have an 18 px box:
        it fills 0.90 of it), so the bound is pi/4 (1 + 2 rim / width). Squares from 11 px, bars and
        crescents do not pass."""
        w, h = stat[cv2.CC_STAT_WIDTH], stat[cv2.CC_STAT_HEIGHT]
        fullest = min(1.0, math.pi / 4.0 * (1.0 + 2.0 * DISC_RIM_PX / max(w, h)))
        return 0.6 <= stat[cv2.CC_STAT_AREA] / float(w * h) <= fullest and 0.6 <= w / h <= 1.0 / 0.6

    def _best_pattern(self, centres: np.ndarray, areas: np.ndarray) -> list[int] | None:
        """Indices (centre, ring in order) of the hole set that forms the part, or None."""
        for centre in np.argsort(-areas):
            distances = np.linalg.norm(centres - centres[centre], axis=1)
            distances[centre] = np.inf
            ring = list(np.argsort(distances)[:self.ring_holes])
            radii = distances[ring]
            if not np.isfinite(radii).all() or radii.max() > 1.25 * radii.min():
                continue
            if np.linalg.norm(centres[ring].mean(axis=0) - centres[centre]) > 0.25 * radii.mean():
                continue
            offsets = centres[ring] - centres[centre]
            angles = np.arctan2(-offsets[:, 1], offsets[:, 0])
            start = int(np.argmax(areas[ring]))
            order = np.argsort((angles - angles[start]) % (2 * math.pi))
            return [int(centre)] + [int(ring[k]) for k in order]
        return None

    @staticmethod
    def _centroid(grey: np.ndarray, seed: np.ndarray, area: float) -> np.ndarray:
        """Centroid of darkness below the level halfway between the hole and its surround."""
        radius = int(math.ceil(math.sqrt(area / math.pi) * 1.6)) + 2
        u0, v0 = int(round(seed[0])), int(round(seed[1]))
        top, left = max(v0 - radius, 0), max(u0 - radius, 0)
        window = grey[top:v0 + radius + 1, left:u0 + radius + 1].astype(float)
        level = 0.5 * (window.min() + _percentile_90(window.ravel()))
        darkness = np.clip(level - window, 0.0, None)
        total = darkness.sum()
        if total <= 0.0:
            return seed.astype(float)
        columns, rows = darkness.sum(axis=0), darkness.sum(axis=1)
        return np.array([columns @ np.arange(left, left + columns.size) / total,
                         rows @ np.arange(top, top + rows.size) / total])


def _percentile_90(values: np.ndarray) -> float:
    """``np.percentile(values, 90)`` (linear interpolation) from a partial sort: a tenth of its time on the
    few hundred pixels of a hole's window, where it was half of the round part's detection."""
    position = 0.9 * (values.size - 1)
    low = int(position)
    high = min(low + 1, values.size - 1)
    ordered = np.partition(values, (low, high))
    return float(ordered[low] + (position - low) * (ordered[high] - ordered[low]))


@dataclass
class BlobTarget:
    """The largest blob inside an HSV range (OpenCV hue 0-180)."""

    hsv_low: tuple[int, int, int] = (0, 120, 70)
    hsv_high: tuple[int, int, int] = (10, 255, 255)
    min_area: float = 20.0
    feature_names: tuple[str, ...] = ("centroid",)

    def __post_init__(self) -> None:
        if any(lo > hi for lo, hi in zip(self.hsv_low, self.hsv_high)):
            raise TargetConfigError(f"empty HSV range {self.hsv_low}..{self.hsv_high}")

    def detect(self, grey: np.ndarray, bgr: np.ndarray | None = None) -> np.ndarray:
        """1x2 centroid (NaN when no blob is large enough); needs the colour image ``bgr``."""
        if bgr is None or bgr.ndim != 3:
            raise TargetConfigError("the blob target needs a colour image (bgr)")
        mask = cv2.inRange(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV), np.array(self.hsv_low), np.array(self.hsv_high))
        count, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
        if count < 2:
            return np.full((1, 2), np.nan)
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[largest, cv2.CC_STAT_AREA] < self.min_area:
            return np.full((1, 2), np.nan)
        return centroids[largest].reshape(1, 2)


TARGET_MODELS = ("aruco", "round_part", "blob")


def make_target(model: str, **parameters) -> ArucoTarget | RoundPartTarget | BlobTarget:
    """The target model by name with its parameters."""
    classes = {"aruco": ArucoTarget, "round_part": RoundPartTarget, "blob": BlobTarget}
    if model not in classes:
        raise TargetConfigError(f"unknown target model {model!r}; one of {TARGET_MODELS}")
    return classes[model](**parameters)
