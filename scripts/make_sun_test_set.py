"""A real sun test set: perspective photos cut from HDR sky panoramas whose sun is in view, at
known yaw and pitch, tone-mapped as a phone would, with the sun's true direction relative to
each view (the panorama's brightest spot is the sun). Nothing here is committed: the HDRIs are
read from where they are (the CC0 Poly Haven presets of npm @pmndrs/assets, `hdri/*.exr.js`,
any .exr file, or Radiance .hdr files such as three.js's `textures/equirectangular/*_1k.hdr`),
and the set is written to OUT.

    python scripts/make_sun_test_set.py OUT HDRI... [--yaws 0,45,...] [--pitch -8]

Needs numpy, Pillow, OpenEXR (for .exr) and opencv-python-headless (for .hdr). OUT gets NAME_yawDDD.jpg (640x480, 65 degrees across) and truth.json: for each photo its
file, the HDRI, the sun's azimuth clockwise from the view direction and its elevation
(degrees). Only HDRIs whose sun shows (over SUNNY_PEAK times the sky's median, between
ELEVATION's degrees up) are used. `cargo bench --bench sun -- --set OUT` scores streetlife's sun on it.
"""

import argparse
import base64
import json
import math
import sys
from pathlib import Path

import numpy as np
from PIL import Image

WIDTH, HEIGHT, HFOV = 640, 480, 65.0
# A sky whose brightest spot is this many times its median has the sun in view, unclouded;
# and a sun between these elevations (degrees) casts shadows whose direction means something
# (higher, they fall straight down; lower, a lamp or the horizon's glow is the brightest).
SUNNY_PEAK = 50.0
ELEVATION = (2.0, 70.0)


def read_hdri(path: Path) -> np.ndarray:
    """Linear RGB, float32, H x W x 3 (equirectangular)."""
    if path.suffix.lower() == ".hdr":
        import cv2

        bgr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if bgr is None or bgr.ndim != 3:
            sys.exit(f"{path}: not a Radiance HDR image OpenCV can read")
        return np.ascontiguousarray(bgr[..., ::-1]).astype(np.float32).clip(0.0, None)
    import OpenEXR

    data = path.read_bytes()
    if path.name.endswith(".js"):
        text = data.decode()
        data = base64.b64decode(text.split("base64,", 1)[1].strip().rstrip(";").strip("'\""))
    tmp = Path("/tmp") / (path.name + ".exr")
    tmp.write_bytes(data)
    f = OpenEXR.File(str(tmp))
    ch = f.channels()
    if "RGB" in ch:
        rgb = ch["RGB"].pixels
    else:
        rgb = np.stack([ch[c].pixels for c in "RGB"], axis=-1)
    tmp.unlink()
    raw = np.nan_to_num(rgb.astype(np.float32), nan=0.0, posinf=65504.0)
    rgb = raw.clip(0.0, None)
    # The presets' lossy compression leaves the sun's pixels in one channel (park's: blue
    # 11,800, red and green 0, negatives round it), so the view showed a blue square where a
    # camera sees a white disc: the sun's pixels and their neighbours with a negative channel
    # get the brightest channel about them in all three.
    peak = rgb.max(axis=-1)
    sun = peak > SUNNY_PEAK * max(float(np.median(luminance(rgb[: rgb.shape[0] // 2]))), 1e-6)
    near = np.zeros_like(sun)
    around = np.zeros_like(peak)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= np.roll(np.roll(sun, dy, 0), dx, 1)
            around = np.maximum(around, np.roll(np.roll(peak * sun, dy, 0), dx, 1))
    fix = sun | (near & (raw.min(axis=-1) < 0.0))
    rgb[fix] = np.maximum(peak, around)[fix][:, None]
    return rgb


def luminance(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def find_sun(rgb):
    """(longitude, latitude) in degrees of the brightest spot (3x3 box), and its strength over
    the upper hemisphere's median. Longitude grows to the right across the panorama (clockwise
    seen from above), 0 at its centre."""
    h, w = rgb.shape[:2]
    lum = luminance(rgb)
    box = sum(np.roll(np.roll(lum, dy, 0), dx, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    v, u = np.unravel_index(np.argmax(box), box.shape)
    lon = ((u + 0.5) / w - 0.5) * 360.0
    lat = 90.0 - (v + 0.5) / h * 180.0
    strength = float(box[v, u] / 9.0 / max(np.median(lum[: h // 2]), 1e-6))
    return lon, lat, strength


def view(rgb, yaw_deg, pitch_deg):
    """A pinhole view (x right, y up, looking along -z), turned right by yaw and up by pitch."""
    h, w = rgb.shape[:2]
    f = 0.5 * WIDTH / math.tan(math.radians(HFOV / 2))
    xs, ys = np.meshgrid(np.arange(WIDTH) + 0.5 - WIDTH / 2, HEIGHT / 2 - (np.arange(HEIGHT) + 0.5))
    d = np.stack([xs, ys, -np.full_like(xs, f)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    p, y = math.radians(pitch_deg), math.radians(yaw_deg)
    # Pitch about x, then yaw about y (turning right: clockwise seen from above).
    dy = d[..., 1] * math.cos(p) - d[..., 2] * math.sin(p)
    dz = d[..., 1] * math.sin(p) + d[..., 2] * math.cos(p)
    dx = d[..., 0]
    dx, dz = dx * math.cos(y) - dz * math.sin(y), dx * math.sin(y) + dz * math.cos(y)
    lon = np.degrees(np.arctan2(dx, -dz))
    lat = np.degrees(np.arcsin(np.clip(dy, -1, 1)))
    u = ((lon / 360.0 + 0.5) * w - 0.5) % w
    v = np.clip((90.0 - lat) / 180.0 * h - 0.5, 0, h - 1)
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - u0)[..., None], (v - v0)[..., None]
    u1, v1 = (u0 + 1) % w, np.minimum(v0 + 1, h - 1)
    return ((1 - fu) * (1 - fv) * rgb[v0, u0] + fu * (1 - fv) * rgb[v0, u1]
            + (1 - fu) * fv * rgb[v1, u0] + fu * fv * rgb[v1, u1])


def tone_map(rgb):
    """As a phone's auto exposure would: the view's median to mid-grey, a soft shoulder for the
    highlights, sRGB."""
    exposure = 0.25 / max(float(np.median(luminance(rgb))), 1e-6)
    x = 1.0 - np.exp(-rgb * exposure * 1.6)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (srgb.clip(0, 1) * 255 + 0.5).astype(np.uint8)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("hdri", nargs="+")
    ap.add_argument("--yaws", default="0,45,90,135,180,225,270,315",
                    help="views' turns from the sun's bearing, degrees")
    ap.add_argument("--pitch", type=float, default=-8.0, help="the views' pitch, degrees")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    truth = []
    for src in map(Path, args.hdri):
        if not src.is_file():
            sys.exit(f"{src}: no such file")
        name = src.name.split(".")[0]
        rgb = read_hdri(src)
        lon, lat, strength = find_sun(rgb)
        sunny = strength >= SUNNY_PEAK and ELEVATION[0] <= lat <= ELEVATION[1]
        print(f"{name}: sun at longitude {lon:.1f}, elevation {lat:.1f} deg, {strength:.0f} x the "
              f"sky's median ({'used' if sunny else 'not used: no sun in view, or overhead'})")
        if not sunny:
            continue
        for off in (float(v) for v in args.yaws.split(",")):
            yaw = lon + off
            file = f"{name}_yaw{int(off):03d}.jpg"
            Image.fromarray(tone_map(view(rgb, yaw, args.pitch))).save(out / file, quality=92)
            truth.append({"file": file, "hdri": src.name,
                          "sun_azimuth_deg": (lon - yaw) % 360.0,
                          "sun_elevation_deg": lat, "pitch_deg": args.pitch})
    (out / "truth.json").write_text(json.dumps(truth, indent=1))
    print(f"wrote {len(truth)} photos and truth.json to {out}")


if __name__ == "__main__":
    main()
