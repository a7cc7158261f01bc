"""Pictures for the results pages, drawn with numpy and Pillow; every function returns a uint8 (H, W, 3) array.

Image grids of slot decompositions and of real versus predicted rollouts, and the results table as a bar plot
of success rates with Wilson 95% error bars.
"""

from pathlib import Path

import numpy as np
import torch
from PIL import Image, ImageDraw, ImageFont
from torch import Tensor

from ..models.blocks import SceneDecoding
from .trajectories import to_uint8_image

BLACK, GREY, WHITE = (0, 0, 0), (225, 225, 225), (255, 255, 255)
# One colour per method, in the order the methods first appear in the table.
PALETTE = [(66, 133, 244), (219, 68, 55), (244, 180, 0), (15, 157, 88), (171, 71, 188), (0, 172, 193)]
RATE_TICKS = (0.0, 0.25, 0.5, 0.75, 1.0)


def tile_grid(rows: list[list[np.ndarray]], gap: int = 2) -> np.ndarray:
    """Equal-sized uint8 (h, w, 3) tiles laid out row by row on white, `gap` pixels apart."""
    h, w, _ = rows[0][0].shape
    columns = max(len(row) for row in rows)
    canvas = np.full((len(rows) * (h + gap) - gap, columns * (w + gap) - gap, 3), 255, np.uint8)
    for i, row in enumerate(rows):
        for j, tile in enumerate(row):
            canvas[i * (h + gap) : i * (h + gap) + h, j * (w + gap) : j * (w + gap) + w] = tile
    return canvas


def image_row(images: Tensor) -> list[np.ndarray]:
    """Tiles of (K, 3, H, W) images, clamped to [0, 1]."""
    return [to_uint8_image(image.clamp(0, 1)) for image in images]


def slot_decomposition(frames: Tensor, decoding: SceneDecoding) -> np.ndarray:
    """One row per frame of `frames` (T, 3, H, W): the frame, its reconstruction, then per slot its mask and
    its masked RGB. `decoding` decodes those frames' slots: image (T, 3, H, W), slot_* (T, N, C, H, W)."""
    masks = decoding.slot_masks.expand_as(decoding.slot_rgb)
    per_slot = torch.stack([masks, decoding.slot_rgb * decoding.slot_masks], dim=2).flatten(1, 2)
    return tile_grid(
        [
            image_row(torch.cat([f[None], r[None], s]))
            for f, r, s in zip(frames, decoding.image, per_slot, strict=True)
        ]
    )


def rollout_comparison(real: Tensor, predicted: Tensor) -> np.ndarray:
    """Real frames (H, 3, S, S) in the top row, the frames predicted for the same steps below."""
    return tile_grid([image_row(real), image_row(predicted)])


def success_bar_plot(table: list[dict], height: int = 300) -> np.ndarray:
    """`report.rows` output as one bar per row: success rate with its Wilson 95% interval, coloured by
    method and labelled with the rate, the method and the task."""
    font = ImageFont.load_default(size=11)
    slot = max([60, *(font.getlength(row[key]) + 12 for row in table for key in ("method", "task"))])
    title = "success rate (Wilson 95% interval)"
    left, top, bottom = 40, 28, 40
    width = max(left + slot * len(table) + 10, font.getlength(title) + 8)
    image = Image.new("RGB", (int(width), height), WHITE)
    draw = ImageDraw.Draw(image)

    def y(rate: float) -> float:
        return top + (1 - rate) * (height - top - bottom)

    draw.text((4, 4), title, fill=BLACK, font=font)
    for tick in RATE_TICKS:
        draw.line([(left, y(tick)), (image.width - 6, y(tick))], fill=GREY)
        draw.text((left - 4, y(tick)), f"{tick:.2f}", fill=BLACK, font=font, anchor="rm")
    methods = list(dict.fromkeys(row["method"] for row in table))
    for i, row in enumerate(table):
        x = left + slot * (i + 0.5)
        colour = PALETTE[methods.index(row["method"]) % len(PALETTE)]
        draw.rectangle([x - 0.3 * slot, y(row["rate"]), x + 0.3 * slot, y(0)], fill=colour)
        low, high = row["ci"]
        draw.line([(x, y(low)), (x, y(high))], fill=BLACK, width=2)
        for end in (low, high):
            draw.line([(x - 6, y(end)), (x + 6, y(end))], fill=BLACK, width=2)
        draw.text((x, y(high) - 3), f"{row['rate']:.2f}", fill=BLACK, font=font, anchor="md")
        draw.text((x, y(0) + 5), row["method"], fill=BLACK, font=font, anchor="ma")
        draw.text((x, y(0) + 20), row["task"], fill=BLACK, font=font, anchor="ma")
    draw.line([(left, top), (left, y(0)), (image.width - 6, y(0))], fill=BLACK)
    return np.asarray(image)


def save_png(image: np.ndarray, path: Path) -> None:
    Image.fromarray(image).save(path)
