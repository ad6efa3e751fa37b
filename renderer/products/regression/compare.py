"""Comparing two renders beyond Monte Carlo noise: per-pixel z-test (with variance) or PSNR / relative MSE."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio

from cameras.atomic import write_text_atomic
from cameras.safeio import MAX_IMAGE_FILE, check_input, read_input

from ...errors import ImageIOError, UnusableInputError
from ...pipeline.imageio import read_exr, read_pixels, to_srgb8, write_png
from .stats import POOLED_BLOCK, POOLED_CLIP, RGB_TO_XYZ, pooled_test, rgb_to_xyz

__all__ = ["CRITERIA", "DEFAULT_CRITERION", "flip_arrays", "Image", "CompareResult", "load_image", "compare",
           "compare_files", "heatmap", "DEFAULT_ALPHA",
           "DEFAULT_PSNR", "DEFAULT_PSNR_8BIT", "DEFAULT_REL_MSE", "QUANTIZATION_MSE", "REPORT_TOOL", "report_paths",
           "heatmap_with_legend", "comparison_picture",
           "render_settings", "settings_differences"]

DEFAULT_ALPHA = 0.01
#: The z-test criteria: ``pooled`` (default, :func:`renderer.products.regression.stats.pooled_test`), ``fwer``
#: (any pixel value rejected, Sidak) and ``mitsuba`` (fewer than 99.75 % of the pixels pass, Sidak).
CRITERIA = ("pooled", "fwer", "mitsuba")
DEFAULT_CRITERION = "pooled"
#: Without variance: the images count as the same when PSNR >= this (dB, peak = the reference's 99.9th
#: percentile) and relative MSE <= :data:`DEFAULT_REL_MSE`.
DEFAULT_PSNR = 35.0
DEFAULT_REL_MSE = 0.01
#: With an 8-bit input (PNG/JPEG): the least PSNR (dB) of the 8-bit sRGB code values (peak 255), after removing
#: :data:`QUANTIZATION_MSE` (see :func:`compare`).
DEFAULT_PSNR_8BIT = 30.0
#: The mean squared difference (in 8-bit steps^2) that rounding alone puts between two 8-bit images of the same
#: picture: each rounding error is uniform on [-1/2, 1/2] (variance 1/12), and there are two.
QUANTIZATION_MSE = 2.0 / 12.0


@dataclass
class Image:
    """A loaded image: ``rgb`` (H, W, 3) linear, optional per-sample ``var`` (H, W, 3), its colour ``space``
    (``"rgb"`` or ``"xyz"``), metadata (``spp`` when known), for 8-bit files the stored sRGB ``codes``
    (H, W, 3) uint8, and for references the per-sample third central moment ``m3`` (H, W, 3) when stored."""

    rgb: np.ndarray
    var: np.ndarray | None = None
    space: str = "rgb"
    meta: dict[str, Any] = field(default_factory=dict)
    codes: np.ndarray | None = None
    m3: np.ndarray | None = None

    @property
    def eight_bit(self) -> bool:
        return self.codes is not None

    @property
    def spp(self) -> int | None:
        for key in ("spp",):
            if key in self.meta:
                try:
                    return int(self.meta[key])
                except (TypeError, ValueError, OverflowError):
                    pass
        try:  # a header that is not an object or whose spp is not a number: unknown (--spp gives it)
            return int(json.loads(self.meta.get("settings", "{}")).get("spp"))
        except (TypeError, ValueError, OverflowError, AttributeError, RecursionError):
            return None


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    x = x / 255.0
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def _image_file(path: str | Path) -> Path:
    """``path`` as a Path when it is a regular file; else :class:`ImageIOError` saying what it is
    (:func:`cameras.safeio.check_input`: a folder, a device, a FIFO...)."""
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise ImageIOError(f"{p}: no such image file")
    check_input(p, "image", MAX_IMAGE_FILE, ImageIOError)
    return p


def load_image(path: str | Path) -> Image:
    """Read an EXR (``R, G, B``; or lincam references: ``mean.*`` and ``var.*``) or an 8-bit PNG/JPEG (sRGB)."""
    p = _image_file(path)
    if p.suffix.lower() in (".png", ".jpg", ".jpeg"):
        try:
            pix, _ = read_pixels(p, "uint8")
        except ImageIOError as e:
            raise UnusableInputError(str(e)) from None
        data = pix.astype(np.float64)
        data = data[:, :, :3] if data.shape[2] >= 3 else np.repeat(data[:, :, :1], 3, axis=2)
        return Image(_srgb_to_linear(data), None, "rgb", {}, data.astype(np.uint8))
    try:
        ch, meta = read_exr(p)
    except ImageIOError as e:
        raise UnusableInputError(str(e)) from None
    if all(f"mean.{c}" in ch for c in "RGB"):
        mean = np.stack([ch[f"mean.{c}"] for c in "RGB"], axis=2).astype(np.float64)
        has_var = [f"var.{c}" in ch for c in "RGB"]
        if any(has_var) and not all(has_var):
            raise UnusableInputError(f"{p}: a reference needs var.R, var.G and var.B, it has only "
                                     f"{', '.join(f'var.{c}' for c, h in zip('RGB', has_var) if h)}")
        var = np.stack([ch[f"var.{c}"] for c in "RGB"], axis=2).astype(np.float64) if "var.R" in ch else None
        m3 = (np.stack([ch[f"m3.{c}"] for c in "RGB"], axis=2).astype(np.float64)
              if all(f"m3.{c}" in ch for c in "RGB") else None)
        return Image(mean, var, meta.get("space", "xyz").lower(), meta, m3=m3)
    if all(c in ch for c in "RGB"):
        rgb = np.stack([ch[c] for c in "RGB"], axis=2).astype(np.float64)
        return Image(rgb, None, "rgb", meta)
    if "Y" in ch:
        y = ch["Y"].astype(np.float64)
        return Image(np.repeat(y[:, :, None], 3, axis=2), None, "rgb", meta)
    raise UnusableInputError(f"{p}: missing channels: expected R, G, B (or mean.R/G/B); found {', '.join(sorted(ch))}")


@dataclass
class CompareResult:
    """Outcome of :func:`compare`. ``same`` is the verdict; ``method`` is ``"z-test"`` or ``"psnr"``."""

    same: bool
    method: str
    pixels: int
    alpha: float | None = None
    alpha_sidak: float | None = None
    criterion: str | None = None
    rejected: int | None = None  # channel values rejected
    rejected_pixels: int | None = None  # pixels with at least one rejected value
    values: int | None = None  # channel values tested (pixels x channels)
    fraction_ok: float | None = None
    worst_z: float | None = None
    psnr: float | None = None
    rel_mse: float | None = None
    region: tuple[int, int, int, int] | None = None  # x, y, w, h of the largest differing region
    thresholds: dict[str, float] = field(default_factory=dict)
    message: str = ""
    pooled: dict[str, Any] | None = None  # the parts of the ``pooled`` criterion
    flip: dict[str, Any] | None = None  # with ``metric="flip"``: mean, mode (LDR/HDR), map path, parameters

    def summary(self) -> str:
        verdict = "SAME" if self.same else "DIFFERENT"
        if self.method == "z-test" and self.criterion == "pooled" and self.pooled is not None:
            p = self.pooled
            why = [w for w, k in (("global", "global_rejected"), ("local", "local_rejected"),
                                  ("scatter", "scatter_rejected")) if p[k]]
            s = (f"{verdict} (pooled z-test, alpha {self.alpha}{', rejected by ' + ' and '.join(why) if why else ''}):"
                 f" global |Z| {p['global_z']:.2f} (limit {self.thresholds['global']:.2f}); "
                 f"{p['local_rejected']} of {p['local_tested']} blocks rejected; scatter t {p['scatter_t']:.2f} "
                 f"(limit {self.thresholds['scatter']:.2f}); worst pixel |z| {self.worst_z:.2f}"
                 + ("" if p["skew_known"] else "; the reference has no third moment: no skew correction"))
        elif self.method == "z-test":
            s = (f"{verdict} (z-test, {self.criterion}): {self.rejected_pixels} of {self.pixels} pixels rejected "
                 f"({self.rejected} of {self.values} channel values) at Sidak alpha {self.alpha_sidak:.2e} (alpha "
                 f"{self.alpha}); worst z {self.worst_z:.2f}")
        elif self.method == "psnr-8bit":
            s = (f"{verdict} (8-bit input: no z-test; PSNR of the 8-bit sRGB values, peak 255, rounding noise of "
                 f"{QUANTIZATION_MSE:.3f} removed from the MSE): PSNR {self.psnr:.2f} dB "
                 f"(>= {self.thresholds['psnr']}), relative MSE {self.rel_mse:.2e} (<= {self.thresholds['rel_mse']})")
        else:
            s = (f"{verdict} (no variance): PSNR {self.psnr:.2f} dB (>= {self.thresholds['psnr']}), relative MSE "
                 f"{self.rel_mse:.2e} (<= {self.thresholds['rel_mse']})")
        if self.region is not None and not self.same:
            x, y, w, h = self.region
            s += f"; largest differing region x={x} y={y} {w}x{h} px"
        return s

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)


def _largest_region(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    if not mask.any():
        return None
    from scipy import ndimage  # heavy: SciPy loads only when a comparison fails

    lab, n = ndimage.label(mask)
    sizes = ndimage.sum(mask, lab, range(1, n + 1))
    k = int(np.argmax(sizes)) + 1
    sl = ndimage.find_objects((lab == k).astype(int))[0]
    return (int(sl[1].start), int(sl[0].start), int(sl[1].stop - sl[1].start), int(sl[0].stop - sl[0].start))


def compare(test: Image, ref: Image, *, spp: int | None = None, alpha: float = DEFAULT_ALPHA,
            criterion: str = DEFAULT_CRITERION, psnr_min: float | None = None,
            rel_mse_max: float = DEFAULT_REL_MSE) -> tuple[CompareResult, np.ndarray]:
    """Compare ``test`` with ``ref``; returns the result and a per-pixel score map (``|z|`` or ``|difference|``).

    With a reference variance (per-sample, as from Mitsuba's ``moment`` integrator): ``criterion="pooled"``
    (default) is :func:`renderer.products.regression.stats.pooled_test` (global, block and clipped-scatter
    parts at ``alpha / 3`` each, the reference's noise at its own ``spp`` and its third moment ``m3`` used when
    stored): its false-alarm rate stays at most ``alpha`` with heavy-tailed Monte Carlo noise. The per-pixel
    criteria: each pixel value gets ``z = |test - mean| sqrt(spp / max(var, 1e-4))`` and ``p = 2 (1 - Phi(z))``;
    the Sidak threshold is ``alpha_s = 1 - (1 - alpha)^(1/n)`` over the ``n`` pixel values; ``"fwer"`` calls the
    images different when any ``p < alpha_s`` (it false-alarms far more often than ``alpha`` at low ``spp``: one
    rare sample on a light is enough); ``"mitsuba"`` only when fewer than 99.75 % of the pixels pass, as
    Mitsuba's render suite does. Without variance: PSNR (peak = the
    reference's 99.9th percentile) and relative MSE ``mean((t - r)^2) / mean(r^2)`` against thresholds
    (``psnr_min`` default :data:`DEFAULT_PSNR`).

    With an 8-bit input (PNG/JPEG: ``test.codes`` or ``ref.codes``) there is no z-test: rounding to 8 bits,
    clipping to [0, 1] and the sRGB curve make the stored values no Monte Carlo estimate. Both images are taken
    as the 8-bit sRGB code values a PNG stores (an EXR side is converted as lincam writes its PNG preview), and
    ``mse = max(mean((t8 - r8)^2) - 1/6, 0)`` removes the rounding noise two 8-bit images of the same picture
    have (:data:`QUANTIZATION_MSE`, so identical renders give an infinite PSNR, not about 56 dB);
    ``PSNR = 10 log10(255^2 / mse)`` must reach ``psnr_min`` (default :data:`DEFAULT_PSNR_8BIT`) and
    ``mse / mean(r8^2)`` stay <= ``rel_mse_max``. ``method`` is then ``"psnr-8bit"``; the score map is
    ``|t8 - r8|`` in 8-bit steps.

    Raises
    ------
    UnusableInputError
        Different sizes, non-finite pixels (NaN or inf in the test image, the reference or its variance), a
        negative variance, an invalid option, or a z-test without the test image's sample count: no verdict.
    """
    eight = test.eight_bit or ref.eight_bit
    if psnr_min is None:
        psnr_min = DEFAULT_PSNR_8BIT if eight else DEFAULT_PSNR
    _check_options(alpha, criterion, psnr_min, rel_mse_max, spp)
    if test.rgb.shape != ref.rgb.shape:
        raise UnusableInputError(f"images differ in size: test {test.rgb.shape[1]}x{test.rgb.shape[0]}, "
                                 f"reference {ref.rgb.shape[1]}x{ref.rgb.shape[0]}")
    for what, a in (("test image", test.rgb), ("reference", ref.rgb), ("reference variance", ref.var)):
        if a is None:
            continue
        bad = ~np.isfinite(a)
        if bad.any():
            y, x = np.argwhere(bad)[0][:2]
            raise UnusableInputError(f"{what}: {int(bad.any(axis=-1).sum())} pixel(s) are not finite (NaN or inf; "
                                     f"first at x={x} y={y}); no verdict on such an image")
    if ref.var is not None and (ref.var < 0).any():
        raise UnusableInputError(f"reference variance: {int((ref.var < 0).any(axis=-1).sum())} pixel(s) are "
                                 "negative; a variance is >= 0")
    t = test.rgb
    if ref.space == "xyz" and test.space == "rgb":
        t = rgb_to_xyz(t)
    H, W = t.shape[:2]
    if eight:
        return _compare_8bit(test, ref, float(psnr_min), float(rel_mse_max))
    if ref.var is not None:
        n_spp = spp or test.spp
        if not n_spp:
            raise UnusableInputError("z-test: the test image's samples per pixel are unknown (no lincam:settings in "
                                     "its header): pass --spp")
        if n_spp < 0 or not np.all(np.isfinite(ref.var)) or np.any(ref.var < 0):  # NaN z would reject nothing
            raise UnusableInputError(f"z-test: spp {n_spp} (from {'--spp' if spp else 'its header'}) and the "
                                     "reference's variance must be positive and finite")
        if criterion == "pooled":
            return _compare_pooled(t, ref, int(n_spp), float(alpha))
        z = np.abs(t - ref.rgb) * np.sqrt(n_spp / np.maximum(ref.var, 1e-4))
        n = z.size
        alpha_s = 1.0 - (1.0 - alpha) ** (1.0 / n)
        z_crit = _z_from_p(alpha_s)
        rejected = int(np.count_nonzero(z > z_crit))
        frac = 1.0 - np.count_nonzero((z > z_crit).any(axis=2)) / (H * W)
        same = rejected == 0 if criterion == "fwer" else frac >= 0.9975
        score = z.max(axis=2)
        region = _largest_region(score > z_crit)
        res = CompareResult(bool(same), "z-test", H * W, alpha, alpha_s, criterion, rejected,
                            int(np.count_nonzero((z > z_crit).any(axis=2))), int(n), float(frac), float(z.max()),
                            region=region, thresholds={"z": z_crit})
        return res, score
    diff = t - ref.rgb
    mse = float(np.mean(diff * diff))
    peak = float(np.percentile(ref.rgb, 99.9)) or 1.0
    psnr = float("inf") if mse == 0 else 10 * math.log10(peak * peak / mse)
    rel = mse / max(float(np.mean(ref.rgb * ref.rgb)), 1e-20)
    same = psnr >= psnr_min and rel <= rel_mse_max
    score = np.abs(diff).max(axis=2)
    region = _largest_region(score > 0.1 * peak)
    res = CompareResult(bool(same), "psnr", H * W, values=int(diff.size), psnr=psnr, rel_mse=rel, region=region,
                        thresholds={"psnr": psnr_min, "rel_mse": rel_mse_max})
    return res, score


def _compare_pooled(t: np.ndarray, ref: Image, spp: int, alpha: float) -> tuple[CompareResult, np.ndarray]:
    """The ``pooled`` criterion of :func:`compare` (the reference's sample count from its header, when known)."""
    ref_spp = ref.spp if ref.spp and ref.spp > 0 else None
    r = pooled_test(t, ref.rgb, ref.var, spp, ref_spp=ref_spp, ref_m3=ref.m3, alpha=alpha)
    H, W = r.z.shape
    region = _largest_region(r.local_mask) if r.local_rejected else _largest_region(r.z > 2 * POOLED_CLIP)
    if region is not None and r.local_rejected:  # blocks -> pixels
        b = POOLED_BLOCK
        x, y, w, h = region
        region = (x * b, y * b, min(w * b, W - x * b), min(h * b, H - y * b))
    res = CompareResult(bool(r.passed), "z-test", H * W, alpha, None, "pooled", values=int(t.size),
                        worst_z=float(r.z.max()), region=region,
                        thresholds={"z": POOLED_CLIP, "global": r.global_q, "local": r.local_q,
                                    "scatter": r.scatter_q},
                        pooled={"global_z": r.global_z, "global_rejected": r.global_rejected,
                                "local_rejected": r.local_rejected, "local_tested": r.local_tested,
                                "local_worst": r.local_worst, "scatter_t": r.scatter_t,
                                "scatter_rejected": r.scatter_rejected, "skew_known": r.skew_known,
                                "ref_spp": ref_spp})
    return res, r.z


def _codes(im: Image) -> np.ndarray:
    """The 8-bit sRGB code values of an image (an 8-bit file's own; an EXR's as lincam writes its PNG)."""
    if im.codes is not None:
        return im.codes.astype(np.float64)
    rgb = im.rgb @ np.linalg.inv(RGB_TO_XYZ).T if im.space == "xyz" else im.rgb
    return to_srgb8(rgb).astype(np.float64)


def _compare_8bit(test: Image, ref: Image, psnr_min: float, rel_mse_max: float) -> tuple[CompareResult, np.ndarray]:
    """The quantization-aware PSNR rule of :func:`compare` for 8-bit inputs."""
    t8, r8 = _codes(test), _codes(ref)
    d = t8 - r8
    mse = max(float(np.mean(d * d)) - QUANTIZATION_MSE, 0.0)
    psnr = float("inf") if mse == 0 else 10 * math.log10(255.0 ** 2 / mse)
    rel = mse / max(float(np.mean(r8 * r8)), 1e-20)
    same = psnr >= psnr_min and rel <= rel_mse_max
    score = np.abs(d).max(axis=2)
    H, W = score.shape
    res = CompareResult(bool(same), "psnr-8bit", H * W, values=int(d.size), psnr=psnr, rel_mse=rel,
                        region=_largest_region(score > 25.5),
                        thresholds={"psnr": psnr_min, "rel_mse": rel_mse_max, "quantization_mse": QUANTIZATION_MSE})
    return res, score


def _check_options(alpha: Any, criterion: Any, psnr_min: Any, rel_mse_max: Any, spp: Any) -> None:
    """Refuse invalid comparison options (:class:`UnusableInputError` naming the option)."""
    def num(x: Any) -> float | None:
        if isinstance(x, bool):
            return None
        try:
            v = float(x)
        except (TypeError, ValueError):
            return None
        return v if math.isfinite(v) else None

    a = num(alpha)
    if a is None or not 0 < a < 1:
        raise UnusableInputError(f"`alpha`: expected a significance level in (0, 1), got {alpha!r}")
    if not isinstance(criterion, str) or criterion not in CRITERIA:
        raise UnusableInputError(f"`criterion`: expected one of {', '.join(map(repr, CRITERIA))}, got {criterion!r}")
    if psnr_min is not None and num(psnr_min) is None:
        raise UnusableInputError(f"`psnr_min`: expected a finite number of dB, got {psnr_min!r}")
    r = num(rel_mse_max)
    if r is None or r <= 0:
        raise UnusableInputError(f"`rel_mse_max`: expected a finite number > 0, got {rel_mse_max!r}")
    if spp is not None and (isinstance(spp, bool) or not isinstance(spp, int | np.integer) or spp <= 0):
        raise UnusableInputError(f"`spp`: expected a positive integer, got {spp!r}")


def _z_from_p(p: float) -> float:
    """The z with 2 (1 - Phi(z)) = p (two-sided), by bisection on erfc."""
    lo, hi = 0.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.erfc(mid / math.sqrt(2)) > p:
            lo = mid
        else:
            hi = mid
    return hi


def heatmap(score: np.ndarray, vmax: float) -> np.ndarray:
    """An 8-bit RGB heat map (black - red - yellow - white) of a score map, saturating at ``vmax``."""
    x = np.clip(np.asarray(score, dtype=np.float64) / max(vmax, 1e-30), 0.0, 1.0)
    r = np.clip(3 * x, 0, 1)
    g = np.clip(3 * x - 1, 0, 1)
    b = np.clip(3 * x - 2, 0, 1)
    return (np.stack([r, g, b], axis=2) * 255).astype(np.uint8)


def heatmap_with_legend(score: np.ndarray, vmax: float, min_width: int = 256,
                        max_scale: int = 16) -> tuple[np.ndarray, int]:
    """The :func:`heatmap` enlarged (nearest neighbour, by an integer factor ``k`` up to ``max_scale`` so small
    images are at least ``min_width`` pixels wide) with a colour bar below it (0 at the left, ``vmax`` at the
    right, after a 2-pixel gap). Returns ``(image (H k + 2 + bar, W k, 3) uint8, k)``."""
    H, W = score.shape
    k = int(min(max_scale, max(1, -(-min_width // W))))
    pic = np.repeat(np.repeat(heatmap(score, vmax), k, axis=0), k, axis=1)
    bar_h = max(8, (H * k) // 12)
    ramp = np.tile(np.linspace(0.0, vmax, W * k)[None, :], (bar_h, 1))
    gap = np.full((2, W * k, 3), 64, dtype=np.uint8)
    return np.concatenate([pic, gap, heatmap(ramp, vmax)], axis=0), k


#: Written into every report (JSON key ``tool``, PNG attribute ``Software``): a file without it was not written
#: by ``compare`` and is never overwritten.
REPORT_TOOL = "lincam compare"


def report_paths(test_path: str | Path, out: str | Path | None = None) -> tuple[Path, Path]:
    """``(<base>.compare.png, <base>.compare.json)``: ``base`` is ``out`` or TEST without its suffix, so a
    report never takes the name of an input (``shot.exr`` -> ``shot.compare.json``, not ``shot.json``)."""
    base = Path(out) if out is not None else Path(test_path).with_suffix("")
    return base.with_name(base.name + ".compare.png"), base.with_name(base.name + ".compare.json")


def _written_by_us(p: Path) -> bool:
    if not p.is_file() or p.is_symlink():  # a FIFO or device is never opened (it could block), a link never ours
        return False
    if p.suffix == ".json":
        try:
            return json.loads(read_input(p, "report", follow_symlinks=False)).get("tool") == REPORT_TOOL
        except (OSError, ValueError, AttributeError, UnicodeDecodeError):
            return False

    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        oiio.geterror()
        return False
    ok = inp.spec().getattribute("Software") == REPORT_TOOL
    inp.close()
    return ok


def _check_report_path(p: Path, inputs: list[Path]) -> None:
    for q in inputs:
        try:
            same = p.exists() and q.exists() and p.samefile(q)
        except OSError:
            same = False
        if same or p.resolve() == q.resolve():
            raise UnusableInputError(f"report {p} would overwrite the input {q}; pass another --out")
    if p.is_dir():
        raise UnusableInputError(f"report {p} is a folder; pass another --out")
    if p.exists() and not _written_by_us(p):
        raise UnusableInputError(f"report {p} exists and was not written by lincam compare; not overwriting it "
                                 "(remove it or pass another --out)")


def render_settings(im: Image) -> dict[str, Any]:
    """What an image's header says was rendered: ``camera`` (its dict), ``size`` (W, H), ``filter``,
    ``sampler``, ``spp``, ``variant``, ``integrator`` (its dict as sorted JSON; each only when known).

    A lincam mean/variance reference without ``lincam:settings`` (written before the header carried them)
    counts as box-filtered: every reference is rendered with one
    (:func:`renderer.products.regression.references.render_moments`).
    """
    out: dict[str, Any] = {"size": (int(im.rgb.shape[1]), int(im.rgb.shape[0]))}
    try:
        cam = json.loads(im.meta["camera"]) if "camera" in im.meta else None
    except ValueError:
        cam = None
    if isinstance(cam, dict):
        out["camera"] = cam
    try:
        st = json.loads(im.meta.get("settings", "{}"))
    except ValueError:
        st = {}
    st = st if isinstance(st, dict) else {}
    rf = (st.get("film") or {}).get("rfilter") if isinstance(st.get("film"), dict) else None
    if isinstance(rf, dict) and "type" in rf:
        out["filter"] = str(rf["type"])
    elif isinstance(st.get("film"), dict):
        out["filter"] = "gaussian"  # a film without a filter: Mitsuba's default
    elif im.var is not None:
        out["filter"] = "box"
    if isinstance(st.get("sampler"), dict) and "type" in st["sampler"]:
        out["sampler"] = str(st["sampler"]["type"])
    if im.spp is not None:
        out["spp"] = im.spp
    if "variant" in st:
        out["variant"] = str(st["variant"])
    integ = st.get("integrator")
    if isinstance(integ, dict) and integ.get("type") == "aov":  # AOVs beside the image: the RGB is the inner one's
        integ = integ.get("integrator", {"type": "path"})
    # "scene's" (an old tiled header) says nothing; "moment" is a reference's own (it wraps the scene's)
    if isinstance(integ, dict) and integ.get("type") not in (None, "scene's", "moment"):
        out["integrator"] = json.dumps(integ, sort_keys=True)
    return out


def _same_camera(a: dict[str, Any], b: dict[str, Any]) -> bool:
    try:
        ma, mb = np.asarray(a["map"], dtype=np.float64), np.asarray(b["map"], dtype=np.float64)
        ra = np.concatenate([np.ravel(a["retina"][k]) for k in ("origin", "ex", "ey")]).astype(np.float64)
        rb = np.concatenate([np.ravel(b["retina"][k]) for k in ("origin", "ex", "ey")]).astype(np.float64)
    except (KeyError, TypeError, ValueError):
        return a == b
    if ma.shape != mb.shape or ra.shape != rb.shape:
        return False
    scale = max(float(np.abs(ma).max()), float(np.abs(mb).max()), 1e-300)
    rscale = max(float(np.abs(ra).max()), float(np.abs(rb).max()), 1e-300)
    return bool(np.allclose(ma, mb, rtol=0, atol=1e-9 * scale) and np.allclose(ra, rb, rtol=0, atol=1e-9 * rscale))


def settings_differences(test: Image, ref: Image) -> list[str]:
    """What differs between the renders' headers, each as ``"what (test X, reference Y)"``: camera, size,
    filter, spp and integrator (these two only between two renders: a reference has its own sample count and
    its moment integrator), variant. A setting missing from either header is not compared."""
    a, b = render_settings(test), render_settings(ref)
    out = []
    if a["size"] != b["size"]:
        out.append(f"size (test {a['size'][0]}x{a['size'][1]}, reference {b['size'][0]}x{b['size'][1]})")
    if "camera" in a and "camera" in b and not _same_camera(a["camera"], b["camera"]):
        ta, tb = a["camera"].get("type", "camera"), b["camera"].get("type", "camera")
        out.append(f"camera (test {ta}, reference {tb}{'' if ta != tb else ', another pose or retina'})")
    for key in ("filter", "spp", "variant", "integrator"):
        if key in ("spp", "integrator") and (test.var is not None or ref.var is not None):
            continue
        if key in a and key in b and a[key] != b[key]:
            out.append(f"{key} (test {a[key]}, reference {b[key]})")
    return out


def compare_files(test_path: str | Path, ref_path: str | Path, *, ref_var: str | Path | None = None,
                  spp: int | None = None, alpha: float = DEFAULT_ALPHA, criterion: str = DEFAULT_CRITERION,
                  psnr_min: float | None = None, rel_mse_max: float = DEFAULT_REL_MSE,
                  out: str | Path | None = None, ignore_settings: bool = False,
                  metric: str | None = None) -> tuple[CompareResult, Path, Path]:
    """Compare two image files; write ``<out>.compare.png`` (heat map) and ``<out>.compare.json`` (report).

    The headers are compared first (:func:`settings_differences`): renders of another camera, size, filter,
    sample count, variant or integrator are refused (:class:`UnusableInputError` saying what differs) unless
    ``ignore_settings``; images of different sizes are refused even then.

    ``ref_var`` is an EXR with the per-sample variance (``R, G, B`` or ``var.*``) in the reference's space.
    ``out`` defaults to TEST without its suffix. A report never replaces an input, nor a file that ``compare``
    did not write (:class:`UnusableInputError`); both are written atomically.

    ``metric="flip"`` adds NVIDIA's FLIP perceptual difference (the ``flip-evaluator`` package) beside the
    verdict: the map ``<out>.flip.png`` (magma) and its mean in ``result.flip`` and the JSON. 8-bit inputs are
    compared as LDR sRGB (their code values / 255), EXRs as HDR linear sRGB (negative values set to 0).
    """
    _check_options(alpha, criterion, psnr_min, rel_mse_max, spp)
    if metric not in (None, "flip"):
        raise UnusableInputError(f"`metric`: expected 'flip' or none, got {metric!r}")
    for p in [test_path, ref_path] + ([ref_var] if ref_var is not None else []):
        _image_file(p)  # what each input is, before any name is made from it
    diff_png, report = report_paths(test_path, out)
    flip_png = diff_png.with_name(diff_png.name.replace(".compare.png", ".flip.png")) if metric else None
    inputs = [Path(test_path), Path(ref_path)] + ([Path(ref_var)] if ref_var is not None else [])
    for p in (diff_png, report) + ((flip_png,) if flip_png else ()):
        _check_report_path(p, inputs)
    if metric == "flip":
        _flip_module()
    test = load_image(test_path)
    ref = load_image(ref_path)
    if ref_var is not None:
        v = load_image(ref_var)
        if v.rgb.shape != ref.rgb.shape:
            raise UnusableInputError(f"variance image {ref_var} is {v.rgb.shape[1]}x{v.rgb.shape[0]}, reference "
                                     f"{ref.rgb.shape[1]}x{ref.rgb.shape[0]}")
        ref.var = v.var if v.var is not None else v.rgb
    if test.rgb.shape[:2] != ref.rgb.shape[:2]:
        raise UnusableInputError(f"images differ in size: test {test.rgb.shape[1]}x{test.rgb.shape[0]}, reference "
                                 f"{ref.rgb.shape[1]}x{ref.rgb.shape[0]} (pixels must correspond, even with "
                                 f"--ignore-settings)")
    diffs = settings_differences(test, ref)
    if diffs and not ignore_settings:
        raise UnusableInputError(f"the renders' settings differ: {'; '.join(diffs)}; pass --ignore-settings to "
                                 "compare them anyway")
    res, score = compare(test, ref, spp=spp, alpha=alpha, criterion=criterion, psnr_min=psnr_min,
                         rel_mse_max=rel_mse_max)
    if res.method == "z-test":
        vmax = 2 * res.thresholds["z"]
    elif res.method == "psnr-8bit":
        vmax = 64.0  # 8-bit steps
    else:
        vmax = max(float(np.percentile(ref.rgb, 99.9)), 1e-6)
    quantity = {"z-test": "|z|", "psnr-8bit": "|difference| in 8-bit steps"}.get(res.method,
                                                                                 "|difference| (linear)")
    pic, scale = heatmap_with_legend(score, vmax)
    write_png(diff_png, pic, linear=False, metadata={"Software": REPORT_TOOL})
    legend = (f"{quantity}: black 0, red, yellow, white >= {vmax:.4g}"
              + ((" (twice the pooled test's clip |z| = 3)" if res.criterion == "pooled" else
                  " (twice the Sidak threshold)") if res.method == "z-test" else "")
              + f"; the strip below the map is the colour bar; pixels enlarged {scale}x")
    res.message = legend
    if flip_png is not None:
        res.flip = _flip(test, ref, flip_png)
    d = json.loads(res.to_json())
    d = {"tool": REPORT_TOOL, "test": str(test_path), "reference": str(ref_path), **d,
         "settings_differ": diffs, "heatmap": {"quantity": quantity, "vmax": vmax, "scale": scale}}
    write_text_atomic(report, json.dumps(d, indent=2) + "\n")
    return res, diff_png, report


def _flip_module() -> Any:
    try:
        import flip_evaluator  # optional: the `flip` extra
    except ImportError:
        raise UnusableInputError("--metric flip: the flip-evaluator package is not installed (pip install "
                                 "'lincam[flip]')") from None
    return flip_evaluator


def flip_arrays(test: np.ndarray, ref: np.ndarray, mode: str = "HDR") -> tuple[np.ndarray, float, dict]:
    """NVIDIA FLIP of ``test`` against ``ref`` ((H, W, 3) linear sRGB for ``"HDR"``, sRGB in [0, 1] for
    ``"LDR"``): ``(magma map (H, W, 3) in [0, 1], mean, parameters)``. Raises UnusableInputError without the
    flip-evaluator package."""
    fl = _flip_module()
    return fl.evaluate(np.ascontiguousarray(ref, dtype=np.float32), np.ascontiguousarray(test, dtype=np.float32),
                       mode)


def _flip(test: Image, ref: Image, out_png: Path) -> dict[str, Any]:
    """The FLIP map (written to ``out_png``, magma) and mean of ``test`` against ``ref``."""
    if test.eight_bit or ref.eight_bit:
        mode = "LDR"
        t, r = _codes(test) / 255.0, _codes(ref) / 255.0
    else:
        mode = "HDR"
        inv = np.linalg.inv(RGB_TO_XYZ).T
        t = test.rgb @ inv if test.space == "xyz" else test.rgb
        r = ref.rgb @ inv if ref.space == "xyz" else ref.rgb
        t, r = np.maximum(t, 0.0), np.maximum(r, 0.0)
    fmap, mean, params = flip_arrays(t, r, mode)
    pic = np.clip(np.asarray(fmap, dtype=np.float64) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    write_png(out_png, pic, linear=False, metadata={"Software": REPORT_TOOL})
    return {"mean": float(mean), "mode": mode, "map": str(out_png),
            "parameters": {k: (float(v) if isinstance(v, int | float) else str(v)) for k, v in params.items()}}


#: A 3x5 pixel font for the colour bar's numbers (rows top to bottom, 3 bits each).
_GLYPHS = {"0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7), "3": (7, 1, 7, 1, 7),
           "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7), "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 1, 1),
           "8": (7, 5, 7, 5, 7), "9": (7, 5, 7, 1, 7), ".": (0, 0, 0, 0, 2), "|": (2, 2, 2, 2, 2),
           "z": (0, 7, 1, 2, 7), "=": (0, 7, 0, 7, 0), " ": (0, 0, 0, 0, 0)}


def _text(t: str, scale: int) -> np.ndarray:
    """``t`` in the 3x5 font, white on transparent: a (5 scale, 4 len(t) scale) bool mask."""
    cols = []
    for ch in t:
        g = _GLYPHS.get(ch, _GLYPHS[" "])
        m = np.array([[(row >> (2 - i)) & 1 for i in range(3)] + [0] for row in g], dtype=bool)
        cols.append(m)
    m = np.concatenate(cols, axis=1) if cols else np.zeros((5, 0), dtype=bool)
    return np.repeat(np.repeat(m, scale, axis=0), scale, axis=1)


def comparison_picture(img: np.ndarray, ref_rgb: np.ndarray, score: np.ndarray, vmax: float,
                       min_width: int = 480) -> tuple[np.ndarray, int]:
    """test | reference | heat map of ``score`` (``|z|``), enlarged (nearest neighbour, by an integer factor ``k`` up
    to 16 so the picture is at least ``min_width`` pixels wide), with a colour bar under the heat map and its
    numbers drawn under the bar (0 at its left, ``vmax / 2`` in the middle, ``vmax`` at its right): the picture of
    a failed fixture test, of the pytest report and of ``lincam regress``'s report.

    Parameters
    ----------
    img, ref_rgb : (H, W, 3) array_like
        The test render and the reference, linear RGB (shown as sRGB).
    score : (H, W) array_like
        The per-pixel score of :func:`compare` (``|z|`` for the z-tests).
    vmax : float
        The score shown white (black is 0).
    min_width : int, optional
        The picture's minimum width in pixels (default 480).

    Returns
    -------
    picture : (H k + bar, 3 W k, 3) uint8 ndarray
    k : int
        The enlargement factor.
    """
    H, W = score.shape
    k = int(min(16, max(1, -(-min_width // (3 * W)))))

    def big(a: np.ndarray) -> np.ndarray:
        return np.repeat(np.repeat(a, k, axis=0), k, axis=1)

    row = np.concatenate([big(to_srgb8(img)), big(to_srgb8(ref_rgb)), big(heatmap(score, vmax))], axis=1)
    bar_h = max(8, (H * k) // 10)
    bar = np.full((bar_h, 3 * W * k, 3), 34, dtype=np.uint8)
    bar[:, 2 * W * k:] = heatmap(np.tile(np.linspace(0.0, vmax, W * k)[None, :], (bar_h, 1)), vmax)
    gap = np.full((2, 3 * W * k, 3), 34, dtype=np.uint8)
    # the bar's numbers under it: 0 at its left end, vmax at its right, the middle value in the middle
    sc = max(1, min(4, (W * k) // 60))
    lab = np.full((5 * sc + 4, 3 * W * k, 3), 34, dtype=np.uint8)
    x0 = 2 * W * k
    for text, where in (("|z| 0", "left"), (f"{vmax / 2:.1f}", "mid"), (f"{vmax:.1f}", "right")):
        m = _text(text, sc)
        w = m.shape[1]
        x = {"left": x0 - 3 * 4 * sc if text.startswith("|") else x0, "mid": x0 + (W * k - w) // 2,
             "right": 3 * W * k - w}[where]
        x = max(0, min(x, 3 * W * k - w))
        lab[2:2 + m.shape[0], x:x + w][m] = 230
    return np.concatenate([row, gap, bar, lab], axis=0), k
