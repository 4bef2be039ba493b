"""Animated previews of motions and herds: GIF, MP4 or a PNG still (``mkmquad render``).

A :class:`Preview` draws a :class:`~mkmquad.render.sources.PreviewSource` in two panels:
the skeletons from the side (the vertical plane along the direction of travel) and from
above, the supporting feet marked (a filled disc in the foot's colour on each supporting
foot), the ground (flat, or the terrain profile and height map), and a caption with the
frame, the time and the gait.  One animal is followed by the camera; a herd is seen whole.

Drawing is vectorized: one :class:`~matplotlib.collections.LineCollection` of bones and one
scatter of supporting feet per panel, whose segments and offsets are replaced each frame
from array operations over all animals and bones.  matplotlib is imported inside the
functions (Agg canvas, no ``pyplot``), so importing this module stays cheap.

Artists carry a ``gid`` so tests can check them without looking at pixels: ``bones-side``,
``bones-top``, ``support-side``, ``support-top``, ``ground-side``, ``grid-side``,
``grid-top``, ``terrain-top`` (height maps only), ``caption``.
"""

from __future__ import annotations

import math
import os
import subprocess

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.errors import FormatError, ValidationError
from mkmquad.render.charts import FOOT_COLORS

PREVIEW_SUFFIXES = (".gif", ".mp4", ".png")
DEFAULT_SIZE = (640, 360)
DPI = 100
#: browsers play GIF frame delays under 20 ms slowly (or at 100 ms): faster motions are
#: previewed on every k-th frame so the GIF stays at most this rate and plays in real time
GIF_MAX_FPS = 50.0
BODY_COLOR = "#333333"
GROUND_COLOR = "#d9ccb0"
GRID_COLOR = "#cfc6b4"
#: height-map cells drawn in the top panel (per side, at most)
TERRAIN_CELLS = 160
_NICE = (1.0, 2.0, 2.5, 5.0)


def nice_step(span: float, n: float) -> float:
    """A round grid step (1, 2, 2.5 or 5 × 10^k metres) giving about ``n`` lines over ``span``."""
    raw = max(span, 1e-9) / max(n, 1.0)
    e = 10.0 ** math.floor(math.log10(raw))
    return next((k * e for k in _NICE if k * e >= raw), 10.0 * e)


def _moving_average(x, k: int):
    """Centred running mean over ``k`` frames along axis 0, edges padded (``x`` (F, C))."""
    if k <= 1 or x.shape[0] < 2:
        return x
    k = min(k, x.shape[0])
    pad = np.concatenate([np.repeat(x[:1], k // 2, axis=0), x, np.repeat(x[-1:], k - 1 - k // 2, axis=0)])
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), pad]), axis=0)
    return (c[k:] - c[:-k]) / k


def travel_direction(positions) -> np.ndarray:
    """Unit horizontal direction ``(dx, dz)`` the side panel looks across.

    The mean displacement of the animals' centroids from the first to the last frame; when
    they hardly move (less than a tenth of a body), the long axis of the first pose.
    """
    c = np.nanmean(positions, axis=2)  # (A, F, 3)
    disp = np.nanmean(c[:, -1, [0, 2]] - c[:, 0, [0, 2]], axis=0)
    ext = np.nanmax(positions[:, 0], axis=1) - np.nanmin(positions[:, 0], axis=1)
    size = float(np.nanmedian(ext.max(axis=1)))
    if np.all(np.isfinite(disp)) and np.hypot(*disp) > 0.1 * max(size, 1e-9):
        return disp / np.hypot(*disp)
    p = positions[0, 0][:, [0, 2]]
    p = p[np.all(np.isfinite(p), axis=1)]
    if p.shape[0] < 2:
        return np.array([0.0, 1.0])
    _, _, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)
    d = vt[0]
    return d if (d[1], d[0]) >= (0, 0) else -d


def _Pixels(rgba):
    """An artist that puts ``rgba`` (H, W, 4) uint8, top row first, on the whole figure
    behind everything.  It calls the renderer directly: ``figimage`` would resample the
    picture every frame (a third of a frame's time) although it is already at 1:1."""
    from matplotlib.artist import Artist

    class Pixels(Artist):
        def __init__(self, image):
            super().__init__()
            self.image = np.ascontiguousarray(image[::-1])  # renderers count rows from the bottom
            self.set_zorder(-1)

        def draw(self, renderer):
            if not self.get_visible():
                return
            gc = renderer.new_gc()
            renderer.draw_image(gc, 0, 0, self.image)
            gc.restore()

    return Pixels(rgba)


class Preview:
    """A figure of a PreviewSource; :meth:`draw` puts frame ``f`` on it.

    Parameters
    ----------
    source : PreviewSource
    size : (int, int)
        Width and height in pixels.
    frame_offset : int
        Frame number of ``source``'s frame 0 in the caption (``--frames A:B`` shows A).

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    side, top : matplotlib.axes.Axes
    forward, lateral : ndarray (3,)
        World directions of the panels' horizontal axis and of the top panel's vertical
        axis (the animals' left when they walk to the right).
    """

    def __init__(self, source, size=DEFAULT_SIZE, frame_offset: int = 0, freeze: bool = True):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.src = source
        self.size = (int(size[0]), int(size[1]))
        self.frame_offset = int(frame_offset)
        w, h = self.size
        # +0.01 px: figure inches * dpi must truncate to exactly w x h pixels
        self.figure = Figure(figsize=((w + 0.01) / DPI, (h + 0.01) / DPI), dpi=DPI)
        FigureCanvasAgg(self.figure)
        d = travel_direction(source.positions)
        self.forward = np.array([d[0], 0.0, d[1]])
        self.lateral = np.cross([0.0, 1.0, 0.0], self.forward)
        self.follow = source.n_animals == 1
        self._layout()
        self._camera()
        self._artists()
        if freeze:
            self._freeze_static()

    # ------------------------------------------------------------------ set-up
    def _layout(self):
        w, h = self.size
        self.font = float(np.clip(min(h, w * 0.6) / 34.0, 5.0, 12.0))
        px = DPI / 72.0
        cap = self.font * px * 1.9  # caption band, pixels
        lab = self.font * 0.8 * px * 1.45  # panel label band above each panel
        m = 4.0
        side_share = 0.58 if self.follow else 0.4
        if w >= h:
            aw, ph = w - 3 * m, h - cap - lab - m
            boxes = [(m, m, aw * side_share, ph), (2 * m + aw * side_share, m, aw * (1 - side_share), ph)]
        else:
            ah = h - cap - 2 * lab - 2 * m
            boxes = [(m, m + lab + ah * (1 - side_share), w - 2 * m, ah * side_share),
                     (m, m, w - 2 * m, ah * (1 - side_share))]
        self.panel_px = [(b[2], b[3]) for b in boxes]
        self.side, self.top = (self.figure.add_axes([b[0] / w, b[1] / h, b[2] / w, b[3] / h]) for b in boxes)
        # labels sit above the panels, where nothing moves (they are drawn once: _freeze_static)
        self._label_at = [((b[0] + 1) / w, (b[1] + b[3] + 2) / h) for b in boxes]
        for ax in (self.side, self.top):
            ax.set_xticks([])
            ax.set_yticks([])
            for s in ax.spines.values():
                s.set_color("#999999")
        # a herd's caption lists gaits: a little smaller, so that three or so fit
        self.caption_font = self.font * (1.0 if self.follow else 0.9)
        self.caption = self.figure.text(m / w, 1 - 0.5 * m / h, "", ha="left", va="top",
                                        fontsize=self.caption_font, family="monospace", gid="caption")

    def _project(self, p):
        """``(..., 3)`` world points -> forward ``u``, lateral ``v``, height ``y``."""
        return p @ self.forward, p @ self.lateral, p[..., 1]

    def _camera(self):
        src = self.src
        pos = src.positions
        u, v, y = self._project(pos)  # (A, F, J)
        size = max(src.body_size, 1e-6)
        if self.follow:
            cu = np.nanmean(u[0], axis=1)
            cv = np.nanmean(v[0], axis=1)
            track = _moving_average(np.stack([cu, cv], axis=1), max(int(round(src.fps)), 1))
            self.cam_u, self.cam_v = track[:, 0], track[:, 1]
            x, z = self._world(self.cam_u, self.cam_v)
            self.cam_y = src.ground.height(x, z)
            du = np.nanmax(np.abs(u[0] - self.cam_u[:, None])) + 0.15 * size
            dv = np.nanmax(np.abs(v[0] - self.cam_v[:, None])) + 0.15 * size
            rel_y = y[0] - self.cam_y[:, None]
        else:
            lo_u, hi_u = np.nanmin(u), np.nanmax(u)
            lo_v, hi_v = np.nanmin(v), np.nanmax(v)
            n = src.n_frames
            self.cam_u = np.full(n, 0.5 * (lo_u + hi_u))
            self.cam_v = np.full(n, 0.5 * (lo_v + hi_v))
            x, z = self._world(self.cam_u[:1], self.cam_v[:1])
            self.cam_y = np.full(n, float(src.ground.height(x, z)[0]))
            du = 0.5 * (hi_u - lo_u) + 0.3 * size
            dv = 0.5 * (hi_v - lo_v) + 0.3 * size
            rel_y = y - self.cam_y[0]
        du, dv = max(du, 0.6 * size), max(dv, 0.3 * size)
        ground_rel = self._ground_profile_range(du)
        ylo = min(float(np.nanmin(rel_y)), ground_rel[0]) - 0.12 * size
        yhi = max(float(np.nanmax(rel_y)), ground_rel[1]) + 0.12 * size
        (pw_s, ph_s), (pw_t, ph_t) = self.panel_px
        # equal scale in each panel: widen whichever extent is short for the panel's shape
        half_u = max(du, 0.5 * (yhi - ylo) * pw_s / ph_s)
        extra = (2 * half_u * ph_s / pw_s) - (yhi - ylo)
        self.side_lim = ((-half_u, half_u), (ylo - 0.25 * extra, yhi + 0.75 * extra))
        half_ut = max(du, dv * pw_t / ph_t)
        self.top_lim = ((-half_ut, half_ut), (-half_ut * ph_t / pw_t, half_ut * ph_t / pw_t))
        self.grid_step = nice_step(2 * half_u, 6)
        self.grid_step_top = nice_step(2 * half_ut, 6)

    def _world(self, u, v):
        """Horizontal world ``(x, z)`` of panel coordinates ``u`` (forward), ``v`` (lateral)."""
        x = u * self.forward[0] + v * self.lateral[0]
        z = u * self.forward[2] + v * self.lateral[2]
        return x, z

    def _ground_profile_range(self, du):
        """Lowest and highest ground under the side panel's line over the whole motion."""
        k = np.linspace(-du, du, 33)
        uu = self.cam_u[::max(len(self.cam_u) // 64, 1), None] + k
        vv = np.broadcast_to(self.cam_v[::max(len(self.cam_v) // 64, 1), None], uu.shape)
        cy = self.cam_y[::max(len(self.cam_y) // 64, 1), None]
        g = self.src.ground.height(*self._world(uu, vv)) - cy
        return float(g.min()), float(g.max())

    def _artists(self):
        from matplotlib.collections import LineCollection
        from matplotlib.colors import to_rgba
        from matplotlib.patches import Polygon

        src = self.src
        # bones grouped by colour (body, then LF RF LH RH): one polyline per group, bones
        # separated by NaN vertices, so a frame updates 5 paths instead of one per bone
        self.bone_order = np.argsort(src.bone_foot, kind="stable")
        groups, counts = np.unique(src.bone_foot, return_counts=True)
        self.bone_groups = tuple(int(g) for g in groups)
        self._group_ends = np.cumsum(counts)[:-1] * 3
        self.bone_colors = np.array([to_rgba(FOOT_COLORS[FEET[k]]) if k >= 0 else to_rgba(BODY_COLOR)
                                     for k in self.bone_groups]).reshape(-1, 4)
        self.foot_colors = np.array([to_rgba(FOOT_COLORS[f]) for f in FEET])
        herd = not self.follow
        lw = 1.6 if not herd else max(0.4, 1.6 / math.sqrt(src.n_animals))
        ms = (5.5 if not herd else max(1.2, 5.5 / math.sqrt(src.n_animals))) ** 2
        (sx, sy), (tx, ty) = self.side_lim, self.top_lim
        for ax, (xl, yl), name in ((self.side, (sx, sy), "side"), (self.top, (tx, ty), "top")):
            ax.set_xlim(*xl)
            ax.set_ylim(*yl)
            ax.set_autoscale_on(False)
        self.top.set_facecolor("#f6f3ec")
        self.ground_patch = Polygon(np.zeros((4, 2)), closed=True, facecolor=GROUND_COLOR,
                                    edgecolor="#8c7a5b", lw=0.8, zorder=1, gid="ground-side")
        self.side.add_patch(self.ground_patch)
        self.grid_side = LineCollection([], colors="#8c7a5b", linewidths=0.8, zorder=1, gid="grid-side")
        self.grid_top = LineCollection([], colors=GRID_COLOR, linewidths=0.6, zorder=1, gid="grid-top")
        self.side.add_collection(self.grid_side)
        self.top.add_collection(self.grid_top)
        self.terrain_image = None
        if src.ground.kind != "flat":
            self._terrain_image()
        self.bones_side = LineCollection([], colors=self.bone_colors, linewidths=lw, zorder=3,
                                         capstyle="round", gid="bones-side")
        self.bones_top = LineCollection([], colors=self.bone_colors, linewidths=lw, zorder=3,
                                        capstyle="round", gid="bones-top")
        self.side.add_collection(self.bones_side)
        self.top.add_collection(self.bones_top)
        self.support_side = self.side.scatter(np.zeros(0), np.zeros(0), s=ms, zorder=4, edgecolors="black",
                                              linewidths=0.5, gid="support-side")
        self.support_top = self.top.scatter(np.zeros(0), np.zeros(0), s=ms, zorder=4, edgecolors="black",
                                            linewidths=0.5, gid="support-top")
        small = dict(ha="left", va="bottom", fontsize=self.font * 0.8, color="#555555")
        self.label_side = self.figure.text(*self._label_at[0], f"side · ticks {self.grid_step:g} m",
                                           gid="label-side", **small)
        self.label_top = self.figure.text(*self._label_at[1], f"above · grid {self.grid_step_top:g} m · "
                                          f"{src.ground.label}", gid="label-top", **small)

    def _freeze_static(self):
        """Draw what never changes once, into an image behind everything: axes frames and
        panel labels (and a herd's terrain map).  Text is most of a frame's drawing time."""
        moving = [self.bones_side, self.bones_top, self.support_side, self.support_top, self.ground_patch,
                  self.grid_side, self.grid_top, self.caption]
        moving += [sp for ax in (self.side, self.top) for sp in ax.spines.values()]
        frozen = [self.label_side, self.label_top]
        if self.terrain_image is not None:
            (frozen if not self.follow else moving).append(self.terrain_image)
        for a in moving:
            a.set_visible(False)
        self._draw_ground(self.cam_u[0], self.cam_v[0], self.cam_y[0])  # places the terrain map
        self.figure.canvas.draw()
        background = np.asarray(self.figure.canvas.buffer_rgba()).copy()
        for a in moving:
            a.set_visible(True)
        for a in frozen:
            a.set_visible(False)
        for ax in (self.side, self.top):
            # the background patch is in the image now; the spines stay live: they are drawn
            # over the ground, as in a full redraw
            ax.patch.set_visible(False)
            ax.xaxis.set_visible(False)
            ax.yaxis.set_visible(False)
        self.figure.patch.set_visible(False)
        self.figure.add_artist(_Pixels(background))

    def _terrain_image(self):
        """Height map of the ground under everything the top panel will show."""
        (tx0, tx1), (ty0, ty1) = self.top_lim
        u0, u1 = self.cam_u.min() + tx0, self.cam_u.max() + tx1
        v0, v1 = self.cam_v.min() + ty0, self.cam_v.max() + ty1
        n = TERRAIN_CELLS
        uu, vv = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n))
        hh = self.src.ground.height(*self._world(uu, vv))
        self._terrain_extent = (u0, u1, v0, v1)
        lo, hi = float(hh.min()), float(hh.max())
        self.terrain_image = self.top.imshow(hh, origin="lower", extent=self._terrain_extent, cmap="YlOrBr",
                                             vmin=lo, vmax=hi + 2.5 * (hi - lo) + 1e-9,
                                             interpolation="bilinear", zorder=0, aspect="auto", gid="terrain-top")

    # ------------------------------------------------------------------ per frame
    def supported(self, f: int) -> np.ndarray:
        """``(A, 4)`` bool: the feet marked as supporting at frame ``f`` (``FEET`` order)."""
        return self.src.contacts[:, f]

    def draw(self, f: int) -> None:
        """Put frame ``f`` (0-based in the source) on the figure's artists."""
        src = self.src
        P = src.positions[:, f]  # (A, J, 3)
        cu, cv, cy = self.cam_u[f], self.cam_v[f], self.cam_y[f]
        u, v, y = self._project(P)
        u, v, y = u - cu, v - cv, y - cy
        self.bones_side.set_segments(self._polylines(u, y))
        self.bones_top.set_segments(self._polylines(u, v))
        on = self.supported(f)
        ai, fi = np.nonzero(on)
        j = src.feet[ai, fi]
        colors = self.foot_colors[fi]
        self.support_side.set_offsets(np.stack([u[ai, j], y[ai, j]], axis=1))
        self.support_side.set_facecolor(colors)
        self.support_top.set_offsets(np.stack([u[ai, j], v[ai, j]], axis=1))
        self.support_top.set_facecolor(colors)
        self._draw_ground(cu, cv, cy)
        self.caption.set_text(self.caption_text(f))

    def _polylines(self, h, w):
        """Bones as one ``(3 n, 2)`` polyline per colour group: child, parent, NaN per bone."""
        a, c, p = self.src.bones[self.bone_order].T
        pts = np.full((a.shape[0], 3, 2), np.nan)
        pts[:, 0, 0], pts[:, 0, 1] = h[a, c], w[a, c]
        pts[:, 1, 0], pts[:, 1, 1] = h[a, p], w[a, p]
        return np.split(pts.reshape(-1, 2), self._group_ends)

    def bone_segments(self, collection):
        """``(B, 2, 2)`` segments drawn by ``bones_side`` or ``bones_top``, in ``src.bones`` order."""
        flat = np.concatenate([pa.vertices for pa in collection.get_paths()]).reshape(-1, 3, 2)[:, :2]
        out = np.empty_like(flat)
        out[self.bone_order] = flat
        return out

    def _draw_ground(self, cu, cv, cy):
        (x0, x1), (y0, _) = self.side_lim
        k = np.linspace(x0, x1, 97)
        g = self.src.ground.height(*self._world(cu + k, np.full_like(k, cv))) - cy
        bottom = y0 - 1.0
        self.ground_patch.set_xy(np.concatenate([np.stack([k, g], 1), [[x1, bottom], [x0, bottom]]]))
        step = self.grid_step
        ticks = np.arange(math.ceil((cu + x0) / step), math.floor((cu + x1) / step) + 1) * step - cu
        gt = self.src.ground.height(*self._world(cu + ticks, np.full_like(ticks, cv))) - cy
        depth = 0.04 * (x1 - x0)
        self.grid_side.set_segments(np.stack([np.stack([ticks, gt], 1), np.stack([ticks, gt - depth], 1)], 1))
        (tx0, tx1), (ty0, ty1) = self.top_lim
        step = self.grid_step_top
        gu = np.arange(math.ceil((cu + tx0) / step), math.floor((cu + tx1) / step) + 1) * step - cu
        gv = np.arange(math.ceil((cv + ty0) / step), math.floor((cv + ty1) / step) + 1) * step - cv
        lines = np.concatenate([
            np.stack([np.stack([gu, np.full_like(gu, ty0)], 1), np.stack([gu, np.full_like(gu, ty1)], 1)], 1),
            np.stack([np.stack([np.full_like(gv, tx0), gv], 1), np.stack([np.full_like(gv, tx1), gv], 1)], 1)])
        self.grid_top.set_segments(lines)
        if self.terrain_image is not None:
            e = self._terrain_extent
            self.terrain_image.set_extent((e[0] - cu, e[1] - cu, e[2] - cv, e[3] - cv))

    def caption_text(self, f: int) -> str:
        """``title  frame N  t s  gait`` (a herd: the animals per gait, most first)."""
        src = self.src
        head = f"{src.title}  frame {f + self.frame_offset}  {(f + self.frame_offset) / src.fps:6.2f} s"
        codes = src.gait_codes[:, f]
        if src.n_animals == 1:
            g = src.gait_names[codes[0]] if codes[0] >= 0 else "-"
            return f"{head}  {g.replace('_', ' ')}"
        vals, counts = np.unique(codes, return_counts=True)
        order = np.argsort(-counts, kind="stable")
        text = f"{head}  {src.n_animals} animals:"
        # monospace: as many gaits (most animals first) as the width holds
        room = int((self.size[0] - 8) / (0.6 * self.caption_font * DPI / 72.0))
        for n, i in enumerate(order):
            part = f" {'-' if vals[i] < 0 else src.gait_names[vals[i]].replace('_', ' ')} {counts[i]}"
            if n and len(text) + len(part) + 2 > room:
                return text + " …"
            text += ("," if n else "") + part
        return text


# --------------------------------------------------------------------------- writing

def ffmpeg_available() -> bool:
    """Whether matplotlib finds the ffmpeg executable (``animation.ffmpeg_path``).

    With no ffmpeg on the PATH and matplotlib's default path, the executable shipped by the
    optional ``imageio-ffmpeg`` wheel (``pip install mkmquad[video]``) is used, so that MP4
    works on a machine that has only pip; a path the user set is never replaced.
    """
    from matplotlib import rcParams
    from matplotlib.animation import FFMpegWriter
    if FFMpegWriter.isAvailable():
        return True
    if rcParams["animation.ffmpeg_path"] != "ffmpeg":
        return False
    try:
        import imageio_ffmpeg
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):  # not installed, or no binary for this platform
        return False
    rcParams["animation.ffmpeg_path"] = exe
    return FFMpegWriter.isAvailable()


def check_output(path, size=DEFAULT_SIZE) -> str:
    """The output's suffix, checked before any drawing (so a failure leaves no file).

    Raises
    ------
    FormatError
        An unknown suffix.
    MkmquadError
        ``.mp4`` without ffmpeg (``kind="missing_dependency"``, naming the missing tool).
    ValidationError
        ``.mp4`` with an odd width or height (H.264 needs even ones).
    """
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in PREVIEW_SUFFIXES:
        raise FormatError(path, "cannot write this preview type", expected=" ".join(PREVIEW_SUFFIXES),
                          found=ext or "no suffix")
    if ext == ".mp4":
        if not ffmpeg_available():
            from matplotlib import rcParams

            from mkmquad.errors import MkmquadError
            raise MkmquadError(f"MP4 needs the ffmpeg program, which is not installed (not found: "
                               f"{rcParams['animation.ffmpeg_path']!r}); write a .gif instead",
                               kind="missing_dependency", path=path)
        if size[0] % 2 or size[1] % 2:
            raise ValidationError(f"{path}: MP4 (H.264) needs an even width and height, got "
                                  f"{size[0]}x{size[1]}")
    return ext


def frame_plan(n_frames: int, fps: float, playback_fps: float | None, ext: str):
    """Frames drawn (indices into the source) and the output's frame rate.

    ``playback_fps`` defaults to the motion's ``fps``.  A GIF faster than
    :data:`GIF_MAX_FPS` shows every k-th frame at ``playback_fps / k`` (same duration).
    """
    rate = float(fps if playback_fps is None else playback_fps)
    if not (math.isfinite(rate) and rate > 0):
        raise ValidationError(f"playback fps: expected a positive number, got {rate}")
    step = max(1, math.ceil(rate / GIF_MAX_FPS - 1e-9)) if ext == ".gif" else 1
    return np.arange(0, n_frames, step), rate / step


class RenderResult:
    """What :func:`render` wrote: ``path``, ``frames`` (drawn, absolute), ``fps`` (output rate), ``size``."""

    def __init__(self, path, frames, fps, size):
        self.path, self.frames, self.fps, self.size = os.fspath(path), frames, fps, size


def gif_delays(n: int, fps: float) -> list:
    """Per-frame GIF delays (ms, multiples of 10: GIF counts centiseconds) whose running sum
    stays within 5 ms of real time ``k / fps`` (one fixed delay would drift: 33 ms -> 30)."""
    t = np.rint(np.arange(n + 1) * 100.0 / fps).astype(np.int64)
    return (np.diff(t) * 10).tolist()


def _gif_writer(fps):
    """matplotlib's PillowWriter, with two changes: each frame is kept as a palette image at
    once (4× less memory than RGB for long previews; GIF frames are palette images anyway),
    and the delays are :func:`gif_delays` so playback keeps real time."""
    from matplotlib.animation import PillowWriter
    from PIL import Image

    class PaletteGifWriter(PillowWriter):
        def grab_frame(self, **savefig_kwargs):
            super().grab_frame(**savefig_kwargs)
            self._frames[-1] = self._frames[-1].convert("RGB").quantize(
                colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)

        def finish(self):
            if not self._frames:  # an error before the first frame: nothing to write
                return
            self._frames[0].save(self.outfile, format="GIF", save_all=True, append_images=self._frames[1:],
                                 duration=gif_delays(len(self._frames), self.fps), loop=0)

    return PaletteGifWriter(fps=fps)


def render(source, path, *, frames=None, size=DEFAULT_SIZE, playback_fps=None, progress=None) -> RenderResult:
    """Write a preview of ``source`` to ``path`` (``.gif``, ``.mp4`` or a ``.png`` still), atomically.

    Parameters
    ----------
    source : PreviewSource
    path : str
    frames : (int, int), optional
        Frames ``[A, B)`` to show; default all.  A PNG shows the middle frame, or A when given.
    size : (int, int)
        Pixels, width and height.
    playback_fps : float, optional
        Frame rate of the animation; default the motion's (real time).
    progress : callable, optional
        Called with ``(done, total)`` after each frame.

    Returns
    -------
    RenderResult
    """
    from mkmquad.formats.atomic import atomic_path

    ext = check_output(path, size)
    start, end = (0, source.n_frames) if frames is None else frames
    if not 0 <= start < end <= source.n_frames:
        raise ValidationError(f"frames: expected 0 <= A < B <= {source.n_frames}, got {start}:{end}")
    if ext == ".png":
        f = start if frames is not None else (start + end - 1) // 2
        # the view of the whole window (travel direction, camera), as the animation would have it
        pv = Preview(source.frames(start, end), size, frame_offset=start)
        pv.draw(f - start)
        with atomic_path(path) as tmp:
            pv.figure.savefig(tmp, format="png", dpi=DPI)
        return RenderResult(path, np.array([f]), None, size)
    sub = source.frames(start, end)
    idx, out_fps = frame_plan(end - start, source.fps, playback_fps, ext)
    pv = Preview(sub, size, frame_offset=start)
    if ext == ".gif":
        writer = _gif_writer(out_fps)
    else:
        from matplotlib.animation import FFMpegWriter
        writer = FFMpegWriter(fps=out_fps, codec="h264")
    with atomic_path(path) as tmp:
        # the writers pick the format from the file's suffix: write beside tmp with it
        real = tmp + ext
        try:
            with writer.saving(pv.figure, real, DPI):
                for k, f in enumerate(idx):
                    pv.draw(int(f))
                    writer.grab_frame()
                    if progress is not None:
                        progress(k + 1, len(idx))
            os.replace(real, tmp)
        except (subprocess.CalledProcessError, BrokenPipeError) as exc:
            # ffmpeg stopped (a codec it lacks, a full disk ...): its own last words say why
            said = getattr(exc, "stderr", None) or b""
            said = said.decode(errors="replace") if isinstance(said, bytes) else str(said)
            last = (said.strip().splitlines() or [type(exc).__name__])[-1]
            raise FormatError(path, "ffmpeg failed", found=last[:200]) from None
        finally:
            if os.path.exists(real):
                os.unlink(real)
    return RenderResult(path, idx + start, out_fps, size)
