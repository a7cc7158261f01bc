"""Building blocks shared by the models: pre-LN transformer layers, sinusoidal and grid position codes."""

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn


def require_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """Refuse a setting that is not one of `choices`, naming the setting and the valid values."""
    if value not in choices:
        raise ValueError(f"Unknown {name} '{value}': choose one of {', '.join(choices)}.")


class KeyValueCache:
    """One attention layer's keys and values (B, heads, tokens, head_dim) for all tokens fed so far.

    `extend` adds a call's keys and values and returns all of them. Without autograd they are written in
    place into buffers that double when full, so a rollout of H steps copies O(H) tokens, not O(H^2); with
    autograd they are concatenated, because earlier calls saved the old keys for the backward pass, and so
    they are inside a compiled graph, where each in-place write would become a copy of the whole buffer.
    Reusing a cleared cache for the next rollout also spares the allocator fresh (page-faulting) memory.
    """

    def __init__(self):
        self.length = 0
        self._keys: Tensor | None = None
        self._values: Tensor | None = None

    def extend(self, keys: Tensor, values: Tensor) -> tuple[Tensor, Tensor]:
        start, end = self.length, self.length + keys.shape[2]
        if torch.is_grad_enabled() or torch.compiler.is_compiling():
            if start:
                keys = torch.cat([self._keys[:, :, :start], keys], dim=2)
                values = torch.cat([self._values[:, :, :start], values], dim=2)
            self._keys, self._values = keys, values
        else:
            if self._keys is None or self._keys.shape[2] < end or self._keys.shape[:2] != keys.shape[:2]:
                self._grow(keys, capacity=2 * end)
            self._keys[:, :, start:end], self._values[:, :, start:end] = keys, values
        self.length = end
        return self._keys[:, :, :end], self._values[:, :, :end]

    def clear(self) -> None:
        """Forget every token but keep the buffers for another rollout of the same batch (which overwrites
        what earlier calls returned)."""
        self.length = 0

    def _grow(self, like: Tensor, capacity: int) -> None:
        keys, values = like.new_empty(2, *like.shape[:2], capacity, like.shape[3]).unbind(0)
        if self.length:
            keys[:, :, : self.length] = self._keys[:, :, : self.length]
            values[:, :, : self.length] = self._values[:, :, : self.length]
        self._keys, self._values = keys, values


class MultiHeadAttention(nn.Module):
    """Multi-head self-attention that can also attend to the cached keys/values of earlier calls."""

    def __init__(self, dim: int, num_heads: int, head_dim: int):
        super().__init__()
        self.num_heads, self.head_dim = num_heads, head_dim
        self.qkv = nn.Linear(dim, 3 * num_heads * head_dim)
        self.out = nn.Linear(num_heads * head_dim, dim)

    def forward(self, x: Tensor, cache: KeyValueCache | None = None) -> Tensor:
        """Attend from `x` (B, L, dim) to the tokens in `cache` (extended by `x`'s) plus `x` itself.

        Every query sees every key: causality across time comes from feeding time steps one call at a time.
        The attention itself (no weights) runs in float32 whatever the layer's dtype: on CPUs the bfloat16
        attention backward is several times slower than the float32 one.
        """
        b, length, _ = x.shape
        qkv = self.qkv(x).view(b, length, 3, self.num_heads, self.head_dim).permute(2, 0, 3, 1, 4)
        q, k, v = qkv.float()
        if cache is not None:
            k, v = cache.extend(k, v)
        y = F.scaled_dot_product_attention(q, k, v).to(x.dtype)
        return self.out(y.transpose(1, 2).reshape(b, length, -1))


class TransformerLayer(nn.Module):
    """Transformer layer with a GELU MLP: pre-LN, x + MHSA(LN(x)) then x + MLP(LN(x)); or, with
    `norm_first=False`, post-LN, LN(x + MHSA(x)) then LN(x + MLP(x)), whose outputs are layer-normalised."""

    def __init__(self, dim: int, num_heads: int, head_dim: int, mlp_dim: int, norm_first: bool = True):
        super().__init__()
        self.norm_first = norm_first
        self.norm_attn = nn.LayerNorm(dim)
        self.attn = MultiHeadAttention(dim, num_heads, head_dim)
        self.norm_mlp = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, mlp_dim), nn.GELU(), nn.Linear(mlp_dim, dim))

    def forward(self, x: Tensor, cache: KeyValueCache | None = None) -> Tensor:
        if not self.norm_first:
            x = self.norm_attn(x + self.attn(x, cache))
            return self.norm_mlp(x + self.mlp(x))
        x = x + self.attn(self.norm_attn(x), cache)
        return x + self.mlp(self.norm_mlp(x))


class TransformerEncoder(nn.Module):
    """A stack of `TransformerLayer`s over a set of tokens (no positional code: permutation-equivariant)."""

    def __init__(self, dim: int, num_layers: int, num_heads: int, head_dim: int, mlp_dim: int):
        super().__init__()
        self.layers = nn.ModuleList(
            TransformerLayer(dim, num_heads, head_dim, mlp_dim) for _ in range(num_layers)
        )

    def forward(self, x: Tensor) -> Tensor:
        for layer in self.layers:
            x = layer(x)
        return x


def sinusoidal_encoding(positions: Tensor, dim: int) -> Tensor:
    """Sinusoidal code of integer `positions` (any shape) -> (*positions.shape, dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, device=positions.device) / half)
    angles = positions.float()[..., None] * freqs
    return torch.cat([angles.sin(), angles.cos()], dim=-1)


def position_grid(height: int, width: int) -> Tensor:
    """(4, H, W) grid [y, x, 1 - y, 1 - x] with coordinates in [0, 1], as in Slot Attention."""
    ys, xs = torch.meshgrid(torch.linspace(0, 1, height), torch.linspace(0, 1, width), indexing="ij")
    return torch.stack([ys, xs, 1 - ys, 1 - xs])


class PositionEmbedding(nn.Module):
    """Adds a learned projection of the coordinate grid to (B, C, H, W) feature maps."""

    def __init__(self, channels: int, height: int, width: int):
        super().__init__()
        self.register_buffer("grid", position_grid(height, width), persistent=False)
        self.proj = nn.Conv2d(4, channels, kernel_size=1)

    def forward(self, x: Tensor) -> Tensor:
        return x + self.proj(self.grid[None])


def power_of_two_exponent(name: str, value: float) -> int:
    """The integer k >= 0 with 2**k == value; a clear error naming the setting otherwise."""
    exponent = math.log2(value) if value > 0 else -1.0
    if not exponent.is_integer() or exponent < 0:
        raise ValueError(f"{name} must be a power of two (1, 2, 4, ...), got {value:g}")
    return int(exponent)


def num_halvings_to_4x4(image_size: int) -> int:
    """How many stride-2 steps take an `image_size` square down to 4x4 (it must be 4 times a power of two)."""
    halvings = (image_size // 4).bit_length() - 1
    if 4 * 2**halvings != image_size:
        raise ValueError(
            f"the convolutional encoder needs an image size of 4 times a power of two, got {image_size}"
        )
    return halvings


def downsampling_encoder(in_channels: int, channels: int, image_size: int, out_dim: int) -> nn.Sequential:
    """Stride-2 4x4 convolutions with ReLUs down to 4x4, flattened and projected to `out_dim` features."""
    layers: list[nn.Module] = []
    for i in range(num_halvings_to_4x4(image_size)):
        layers += [
            nn.Conv2d(in_channels if i == 0 else channels, channels, 4, stride=2, padding=1),
            nn.ReLU(),
        ]
    return nn.Sequential(*layers, nn.Flatten(), nn.Linear(channels * 16, out_dim))


class SceneDecoding(NamedTuple):
    """Decoder output: the composed image, per-slot RGB and per-slot masks (softmax over slots)."""

    image: Tensor  # (..., 3, H, W)
    slot_rgb: Tensor  # (..., N, 3, H, W)
    slot_masks: Tensor  # (..., N, 1, H, W), sums to 1 over N


class SceneModel(nn.Module):
    """Interface of a scene parser: frames -> a set of N latent vectors ("slots") -> frames."""

    num_slots: int
    slot_dim: int

    def encode_frame(self, frame: Tensor, prev_slots: Tensor | None = None) -> Tensor:
        """Slots (B, N, D) of `frame` (B, 3, H, W), given the previous frame's slots (None on a first frame)."""
        raise NotImplementedError

    def decode(self, slots: Tensor) -> SceneDecoding:
        """Decode slots (..., N, D) into the composed image and per-slot RGB and masks."""
        raise NotImplementedError

    def track_still(self, frame: Tensor, times: int, prev_slots: Tensor | None = None) -> Tensor:
        """Slots (B, N, D) after tracking `frame` (B, 3, H, W) held still for `times` frames from `prev_slots`
        (as `encode_video` of the repeated frame)."""
        for _ in range(times):
            prev_slots = self.encode_frame(frame, prev_slots)
        return prev_slots

    def encode_video(self, frames: Tensor, prev_slots: Tensor | None = None) -> Tensor:
        """Slots (B, T, N, D) of a clip (B, T, 3, H, W), recursively from `prev_slots`."""
        slots = []
        for t in range(frames.shape[1]):
            prev_slots = self.encode_frame(frames[:, t], prev_slots)
            slots.append(prev_slots)
        return torch.stack(slots, dim=1)
