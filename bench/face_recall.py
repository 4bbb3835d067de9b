"""Recall of the robot's face detector against face size and head yaw, at 320x240 and 640x480.

The simulator labels a face by geometry; on the robot a face exists only when hri_perception's Haar
detector finds it. This script measures how often it does, so the simulator can follow
(``SimConfig.face_labels: recall``, ``sim_human/face_recall.py``).

Scenes: the astronaut's real head (scikit-image, and its mirror image) with her shoulders, pasted
onto real backgrounds (the simulator's room and three scikit-image photos) at random positions,
scaled so that the head (crown to chin) is N px high at 320x240. Each scene is composed once at
640x480 and area-averaged 2x2 to 320x240, so a head of N px at QVGA is 2N px at VGA, as Pepper's
top camera delivers either mode from one sensor.

Head yaw is approximated: the head is a vertical cylinder whose front half carries the photo's
texture; turned by yaw, column x of the head shows the texture at angle asin(x / R) + yaw, and the
part of the cylinder the photo does not show (the side and back) repeats the texture's edge, her
hair. The silhouette keeps its width, the face foreshortens towards one side and the far half
disappears, but there is no nose profile, ear or self-shadowing, and the frontal Haar cascade's
own behaviour does the rest. A check on a real profile (the cameraman of scikit-image's camera
photo, head turned roughly 60-80 degrees by eye, and his mirror image) is printed beside the table.

A frame counts as a detection when the pipeline's face (the first box, the one hri_perception
reports) is centred on the pasted head; a first box elsewhere counts as a miss and is reported.
The detector runs with the robot's parameters from ``hri_perception/config/hri_perception_robot.yaml``
at both resolutions (the file's image size is the camera mode; 320x240 only changes that), on one
OpenCV thread. Faces found on photos without a person are counted too: the simulator never invents
a face, the robot may.

Writes ``sim_human/data/face_recall.csv`` (atomically) and a plot; prints the table.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from hri_perception.faces import Box, FaceDetector
from sim_human.camera import HEAD_RADIUS_M, Camera
from sim_human.config import SimConfig
from sim_human.face_recall import CSV_COLUMNS, RESOLUTIONS
from skimage import data
from socialdqn_common.files import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src/hri_perception/config"
ROBOT_PARAMS = CONFIG / "hri_perception_robot.yaml"
CSV_PATH = ROOT / "src/sim_human/sim_human/data/face_recall.csv"
PLOT_PATH = ROOT / "docs/img/face_recall.png"

# Head boxes (x0, y0, x1, y1) read by eye off the 512x512 photos: crown of the hair to the chin,
# hair edge to hair edge. The astronaut faces the camera; the cameraman is seen in profile.
ASTRONAUT_HEAD = (153, 27, 298, 183)
CAMERAMAN_HEAD = (158, 68, 268, 215)
SIZES_QVGA = (10, 12, 14, 16, 18, 20, 22, 24, 27, 30, 34, 38, 44, 50, 60, 75, 95)
YAWS_DEG = (0, 15, 30, 45, 60, 75, 90)
PROFILE_SIZES_QVGA = (30, 50, 75, 95)
NEGATIVES = ("coffee", "chelsea", "rocket", "brick", "page", "text", "horse", "hubble_deep_field", "moon", "coins",
             "clock", "grass", "gravel", "immunohistochemistry", "retina")
VGA = RESOLUTIONS["vga"]


@dataclass(frozen=True)
class Head:
    """A grey photo and the head in it; ``profile`` heads are not turned (they are real profiles)."""

    name: str
    photo: np.ndarray
    box: tuple[int, int, int, int]


def heads(mirror: bool = True) -> tuple[list[Head], list[Head]]:
    """(frontal heads, real profile heads), each with its mirror image."""
    astronaut = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY)
    cameraman = data.camera()

    def both(name: str, photo: np.ndarray, box: tuple[int, int, int, int]) -> list[Head]:
        x0, y0, x1, y1 = box
        width = photo.shape[1]
        flipped = Head(f"{name} mirrored", np.ascontiguousarray(photo[:, ::-1]), (width - x1, y0, width - x0, y1))
        return [Head(name, photo, box)] + ([flipped] if mirror else [])

    return both("astronaut", astronaut, ASTRONAUT_HEAD), both("cameraman", cameraman, CAMERAMAN_HEAD)


def backgrounds() -> dict[str, np.ndarray]:
    """640x480 grey backgrounds: the simulator's empty room and three scikit-image photos."""
    camera = Camera(SimConfig())
    room = camera.panorama[:, camera.max_shift:camera.max_shift + camera.width]
    photos = {"room": room, "coffee": cv2.cvtColor(data.coffee(), cv2.COLOR_RGB2GRAY),
              "rocket": cv2.cvtColor(data.rocket(), cv2.COLOR_RGB2GRAY), "brick": data.brick()}
    out = {}
    for name, image in photos.items():
        height, width = image.shape
        crop_w = min(width, height * 4 // 3)
        crop_h = crop_w * 3 // 4
        x, y = (width - crop_w) // 2, (height - crop_h) // 2
        out[name] = cv2.resize(image[y:y + crop_h, x:x + crop_w], VGA, interpolation=cv2.INTER_AREA
                               if crop_w >= VGA[0] else cv2.INTER_LINEAR)
    return out


def cut_out(head: Head) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
    """(patch, alpha 0-1, head box in the patch): the head ellipse and shoulders below it, edges feathered."""
    x0, y0, x1, y1 = head.box
    w, h = x1 - x0, y1 - y0
    px0, px1 = max(0, x0 - w // 2), min(head.photo.shape[1], x1 + w // 2)
    py1 = min(head.photo.shape[0], y1 + int(0.6 * h))
    patch = head.photo[y0:py1, px0:px1].astype(np.float32)
    mask = np.zeros(patch.shape, np.float32)
    centre = ((x0 + x1) // 2 - px0, h // 2)
    cv2.ellipse(mask, centre, (w // 2, h // 2), 0, 0, 360, 1.0, -1)
    for top, half_width in ((0.9, 0.3), (1.15, 0.9)):  # neck, then shoulders
        mask[int(top * h):, max(0, centre[0] - int(half_width * w)):centre[0] + int(half_width * w)] = 1.0
    feather = max(3, w // 30) | 1
    mask = cv2.GaussianBlur(mask, (feather, feather), 0)
    return patch, mask, (x0 - px0, 0, x1 - px0, h)


def turn_head(patch: np.ndarray, box: tuple[int, int, int, int], yaw_deg: float) -> np.ndarray:
    """The head region of ``patch`` turned by ``yaw_deg`` on a vertical cylinder (see the module docstring)."""
    if yaw_deg == 0:
        return patch
    x0, y0, x1, y1 = box
    radius = (x1 - x0) / 2
    centre = (x0 + x1) / 2
    columns = np.arange(x0, x1, dtype=np.float32) + 0.5
    seen = np.arcsin(np.clip((columns - centre) / radius, -1.0, 1.0))
    source = np.clip(seen + math.radians(yaw_deg), -math.pi / 2, math.pi / 2)
    map_x = np.tile(centre + radius * np.sin(source) - 0.5, (y1 - y0, 1)).astype(np.float32)
    map_y = np.repeat(np.arange(y0, y1, dtype=np.float32)[:, None], x1 - x0, axis=1)
    out = patch.copy()
    out[y0:y1, x0:x1] = cv2.remap(patch, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out


def compose(background: np.ndarray, head: Head, size_qvga: float, yaw_deg: float,
            centre: tuple[float, float]) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """A 640x480 scene with the head ``2 * size_qvga`` px high centred at ``centre`` (VGA px); its box."""
    patch, mask, box = cut_out(head)
    patch = turn_head(patch, box, yaw_deg)
    scale = 2 * size_qvga / (box[3] - box[1])
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    patch = cv2.resize(patch, None, fx=scale, fy=scale, interpolation=interpolation)
    mask = cv2.resize(mask, (patch.shape[1], patch.shape[0]), interpolation=interpolation)
    head_w, head_h = (box[2] - box[0]) * scale, (box[3] - box[1]) * scale
    left = int(round(centre[0] - (box[0] + box[2]) / 2 * scale))
    top = int(round(centre[1] - head_h / 2))
    frame = background.astype(np.float32)
    fx0, fy0 = max(0, left), max(0, top)
    fx1, fy1 = min(VGA[0], left + patch.shape[1]), min(VGA[1], top + patch.shape[0])
    sub_p = patch[fy0 - top:fy1 - top, fx0 - left:fx1 - left]
    sub_m = mask[fy0 - top:fy1 - top, fx0 - left:fx1 - left]
    frame[fy0:fy1, fx0:fx1] = sub_m * sub_p + (1 - sub_m) * frame[fy0:fy1, fx0:fx1]
    box_vga = (centre[0] - head_w / 2, centre[1] - head_h / 2, centre[0] + head_w / 2, centre[1] + head_h / 2)
    return np.clip(frame + 0.5, 0, 255).astype(np.uint8), box_vga


def to_qvga(frame: np.ndarray) -> np.ndarray:
    return cv2.resize(frame, RESOLUTIONS["qvga"], interpolation=cv2.INTER_AREA)


def robot_detector() -> FaceDetector:
    """hri_perception's face detector with the robot's parameters (as its node builds it)."""
    params = yaml.safe_load(ROBOT_PARAMS.read_text())["hri_perception"]["ros__parameters"]
    return FaceDetector(params["haar_scale_factor"], params["haar_min_neighbors"], params["haar_min_size"])


def outcome(boxes: list[Box], head_box: tuple[float, float, float, float], factor: float) -> str:
    """'hit' when the first box is centred inside the head box, 'elsewhere' when it is not, else 'none'."""
    if not boxes:
        return "none"
    x, y, w, h = boxes[0]
    cx, cy = (x + w / 2) * factor, (y + h / 2) * factor
    x0, y0, x1, y1 = head_box
    return "hit" if x0 <= cx <= x1 and y0 <= cy <= y1 else "elsewhere"


def scenes(heads_: list[Head], backs: dict[str, np.ndarray], size: float, positions: int, rng: np.random.Generator):
    """Every head on every background at ``positions`` random places where the whole head fits."""
    half_h = size  # the head is 2 * size VGA px high
    for head in heads_:
        half_w = half_h * (head.box[2] - head.box[0]) / (head.box[3] - head.box[1])
        for name, back in backs.items():
            for _ in range(positions):
                centre = (rng.uniform(half_w + 2, VGA[0] - half_w - 2), rng.uniform(half_h + 2, VGA[1] * 0.75))
                yield head, name, back, centre


def measure(detectors: dict[str, FaceDetector], sizes, yaws, positions: int, seed: int,
            heads_: list[Head], backs: dict[str, np.ndarray]) -> tuple[list[dict], dict]:
    """Rows of the CSV (one per size, yaw, resolution) and the count of first boxes off the head."""
    rows, elsewhere = [], dict.fromkeys(detectors, 0)
    rng = np.random.default_rng(seed)
    for size in sizes:
        for yaw in yaws:
            counts = {res: [0, 0] for res in detectors}
            for head, _, back, centre in scenes(heads_, backs, size, positions, rng):
                vga, box = compose(back, head, size, yaw, centre)
                for res, detector in detectors.items():
                    frame = vga if res == "vga" else to_qvga(vga)
                    result = outcome(detector.detect(frame), box, VGA[0] / frame.shape[1])
                    counts[res][0] += 1
                    counts[res][1] += result == "hit"
                    elsewhere[res] += result == "elsewhere"
            for res, (trials, hits) in counts.items():
                rows.append({"face_height_qvga_px": size, "yaw_deg": yaw, "resolution": res, "trials": trials,
                             "detections": hits, "recall": round(hits / trials, 3)})
    return rows, elsewhere


def negatives() -> list[np.ndarray]:
    """scikit-image photos without a person, and the simulator's empty room, at 640x480 grey."""
    out = [backgrounds()["room"]]
    for name in NEGATIVES:
        image = getattr(data, name)()
        if image.ndim == 3:
            image = cv2.cvtColor(image[..., :3], cv2.COLOR_RGB2GRAY)
        if image.dtype != np.uint8:
            image = (255 * (image.astype(np.float64) / image.max())).astype(np.uint8)
        out.append(cv2.resize(image, VGA, interpolation=cv2.INTER_AREA))
    return out


def false_faces(detectors: dict[str, FaceDetector]) -> dict[str, int]:
    """How many photos without a person get a face (the simulator never invents one)."""
    images = negatives()
    return {res: sum(bool(d.detect(n if res == "vga" else to_qvga(n))) for n in images)
            for res, d in detectors.items()}


def csv_text(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def table(rows: list[dict], resolutions, yaws) -> str:
    """Recall per face height (rows) and yaw (columns), one block per resolution, as a Markdown table."""
    lookup = {(r["face_height_qvga_px"], r["yaw_deg"], r["resolution"]): r["recall"] for r in rows}
    sizes = sorted({r["face_height_qvga_px"] for r in rows})
    header = "| head height, QVGA px (VGA px) | m from Pepper | " + " | ".join(
        f"{res.upper()} {yaw}°" for res in resolutions for yaw in yaws) + " |"
    lines = [header, "|" + "---|" * (2 + len(resolutions) * len(yaws))]
    focal = Camera(SimConfig()).focal
    for size in sizes:
        cells = [f"{lookup[(size, yaw, res)]:.2f}" for res in resolutions for yaw in yaws]
        lines.append(f"| {size} ({2 * size}) | {2 * HEAD_RADIUS_M * focal / size:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(rows: list[dict], resolutions, yaws, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(resolutions), figsize=(5.5 * len(resolutions), 4), sharey=True)
    for ax, res in zip(np.atleast_1d(axes), resolutions, strict=True):
        for yaw in yaws:
            points = sorted((r["face_height_qvga_px"], r["recall"]) for r in rows
                            if r["resolution"] == res and r["yaw_deg"] == yaw)
            ax.plot(*zip(*points, strict=True), marker="o", ms=3, label=f"yaw {yaw}°")
        ax.set_xscale("log")
        ax.set_xlabel("head height, crown to chin (px at 320x240)")
        ax.set_title(f"Haar detector at {RESOLUTIONS[res][0]}x{RESOLUTIONS[res][1]} (robot parameters)")
        ax.grid(True, which="both", alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("recall")
    np.atleast_1d(axes)[-1].legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    os.replace(tmp, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--positions", type=int, default=3, help="random places per head and background")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=CSV_PATH, help="the CSV to write")
    parser.add_argument("--plot", type=Path, default=PLOT_PATH, help="the PNG to write ('' = none)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    resolutions = tuple(RESOLUTIONS)
    detector = robot_detector()
    detectors = dict.fromkeys(resolutions, detector)
    frontal, profiles = heads()
    backs = backgrounds()
    start = time.perf_counter()
    rows, elsewhere = measure(detectors, SIZES_QVGA, YAWS_DEG, args.positions, args.seed, frontal, backs)
    profile_rows, _ = measure(detectors, PROFILE_SIZES_QVGA, (0,), args.positions, args.seed, profiles, backs)
    atomic_write_text(args.out, csv_text(rows))
    if str(args.plot):
        plot(rows, resolutions, YAWS_DEG, args.plot)
    print(f"robot detector: scale_factor {detector.scale_factor}, min_neighbors {detector.min_neighbors}, "
          f"min_size {detector.min_size}")
    print(table(rows, resolutions, YAWS_DEG))
    trials = rows[0]["trials"]
    print(f"{trials} scenes per cell ({len(frontal)} heads x {len(backs)} backgrounds x {args.positions} places); "
          f"first box off the head: " + ", ".join(f"{res} {n}" for res, n in elsewhere.items()))
    print(f"photos without a person that get a face (of {len(NEGATIVES) + 1}): "
          + ", ".join(f"{res} {n}" for res, n in false_faces(detectors).items()))
    for res in resolutions:
        found = [f"{r['face_height_qvga_px']} px {r['detections']}/{r['trials']}" for r in profile_rows
                 if r["resolution"] == res]
        print(f"real profile (the cameraman, head turned roughly 60-80 deg) at {res}: " + ", ".join(found))
    print(f"wrote {args.out} in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
