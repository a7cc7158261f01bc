"""SAVi: recursive slot-based scene parsing (CNN encoder, Slot Attention corrector, transformer transition,
spatial broadcast decoder)."""

import math

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from .blocks import (
    PositionEmbedding,
    SceneDecoding,
    SceneModel,
    TransformerLayer,
    power_of_two_exponent,
    require_choice,
)

SLOT_INITS = ("learned", "sampled")
TRANSITION_NORMS = ("pre", "post")


class SlotAttention(nn.Module):
    """Slot Attention: slots compete for input locations (softmax over slots), then a GRU + residual MLP.

    The keys and values of the L input locations are never formed: q . (W_k x) = (q W_k) . x, and the
    attention-weighted mean of W_v x is W_v applied to the weighted mean of x. Projecting the N slots
    instead of the L locations gives the same result with about L / N times fewer multiplications (N = 4
    slots against L = 4096 locations of a 64x64 frame).
    """

    def __init__(self, slot_dim: int, input_dim: int, mlp_dim: int, eps: float = 1e-8):
        super().__init__()
        self.eps, self.scale = eps, slot_dim**-0.5
        self.norm_inputs, self.norm_slots, self.norm_mlp = (
            nn.LayerNorm(input_dim),
            nn.LayerNorm(slot_dim),
            nn.LayerNorm(slot_dim),
        )
        self.to_q = nn.Linear(slot_dim, slot_dim, bias=False)
        self.to_k = nn.Linear(input_dim, slot_dim, bias=False)
        self.to_v = nn.Linear(input_dim, slot_dim, bias=False)
        self.gru = nn.GRUCell(slot_dim, slot_dim)
        self.mlp = nn.Sequential(nn.Linear(slot_dim, mlp_dim), nn.ReLU(), nn.Linear(mlp_dim, slot_dim))

    def forward(self, slots: Tensor, inputs: Tensor, iterations: int) -> tuple[Tensor, Tensor]:
        """Refine `slots` (B, N, D) against `inputs` (B, L, input_dim) for `iterations` steps; returns them
        and the last step's attention (B, N, L), which sums to 1 over the slots at every location."""
        inputs = self.norm_inputs(inputs)
        b, n, d = slots.shape
        for _ in range(iterations):
            queries = self.to_q(self.norm_slots(slots)) @ self.to_k.weight  # (B, N, input_dim)
            logits = queries @ inputs.transpose(1, 2) * self.scale  # (B, N, L)
            attn = logits.softmax(dim=1)
            weights = attn + self.eps
            pooled = (weights / weights.sum(dim=-1, keepdim=True)) @ inputs  # weighted mean over locations
            slots = self.gru(self.to_v(pooled).reshape(-1, d), slots.reshape(-1, d)).view(b, n, d)
            slots = slots + self.mlp(self.norm_mlp(slots))
        return slots, attn


class ConvEncoder(nn.Module):
    """5x5 CNN with a coordinate embedding, then a per-location MLP: image -> (B, H*W / downsample^2, out_dim).

    With `downsample` > 1 the first log2(downsample) convolutions have stride 2, so Slot Attention reads a
    coarser feature map (downsample 2: a quarter of the locations).
    """

    def __init__(self, image_size: int, channels: int, num_layers: int, out_dim: int, downsample: int = 1):
        super().__init__()
        strided = power_of_two_exponent("encoder downsample", downsample)
        self.grid_size = image_size // downsample
        if strided > num_layers or image_size % downsample:
            raise ValueError(
                f"encoder downsample {downsample} needs at least {strided} encoder layers and an image size "
                f"divisible by it (got {num_layers} layers, image size {image_size})"
            )
        layers: list[nn.Module] = []
        for i in range(num_layers):
            stride = 2 if i < strided else 1
            in_channels = 3 if i == 0 else channels
            layers.append(nn.Conv2d(in_channels, channels, kernel_size=5, stride=stride, padding=2))
            if i < num_layers - 1:
                layers.append(nn.ReLU())
        self.cnn = nn.Sequential(*layers)
        self.pos = PositionEmbedding(channels, self.grid_size, self.grid_size)
        self.mlp = nn.Sequential(
            nn.LayerNorm(channels), nn.Linear(channels, out_dim), nn.ReLU(), nn.Linear(out_dim, out_dim)
        )

    def forward(self, image: Tensor) -> Tensor:
        features = self.pos(self.cnn(image))
        return self.mlp(features.flatten(2).transpose(1, 2))


class BroadcastDecoder(nn.Module):
    """Spatial broadcast decoder: each slot is tiled on a small grid and upsampled to RGB + a mask logit.

    The transposed convolutions upsample to `resolution` (default: the image size), followed by
    `conv_layers` stride-1 convolutions; a smaller resolution decodes there and bilinearly resizes the RGB
    and mask logits to the image size, which is cheaper.
    """

    def __init__(
        self,
        slot_dim: int,
        image_size: int,
        channels: int,
        broadcast_size: int,
        resolution: int | None = None,
        conv_layers: int = 1,
    ):
        super().__init__()
        resolution = resolution or image_size
        if resolution > image_size:
            raise ValueError(f"decoder resolution {resolution} exceeds the image size {image_size}")
        num_upsamples = power_of_two_exponent(
            f"decoder resolution {resolution} divided by the broadcast size", resolution / broadcast_size
        )
        self.broadcast_size, self.image_size = broadcast_size, image_size
        self.pos = PositionEmbedding(slot_dim, broadcast_size, broadcast_size)
        layers: list[nn.Module] = []
        in_channels = slot_dim
        for _ in range(num_upsamples):
            layers += [
                nn.ConvTranspose2d(in_channels, channels, 5, stride=2, padding=2, output_padding=1),
                nn.ReLU(),
            ]
            in_channels = channels
        for _ in range(conv_layers):
            layers += [nn.Conv2d(in_channels, channels, 5, padding=2), nn.ReLU()]
            in_channels = channels
        layers.append(nn.Conv2d(in_channels, 4, 1))
        self.cnn = nn.Sequential(*layers)

    def forward(self, slots: Tensor) -> SceneDecoding:
        """Decode slots (..., N, D) into the composed image and per-slot RGB and masks."""
        *lead, n, d = slots.shape
        grid = slots.reshape(-1, d, 1, 1).expand(-1, -1, self.broadcast_size, self.broadcast_size)
        out = self.cnn(self.pos(grid))
        if out.shape[-1] != self.image_size:
            out = F.interpolate(out, size=self.image_size, mode="bilinear", align_corners=False)
        out = out.view(*lead, n, 4, *out.shape[-2:])
        rgb, masks = out[..., :3, :, :], out[..., 3:, :, :].softmax(dim=-4)
        return SceneDecoding((rgb * masks).sum(dim=-4), rgb, masks)


class SAVi(SceneModel):
    """Slot Attention for Video: parses each frame into `num_slots` slots, tracking them across frames.

    The first frame refines initial slots for `first_iterations` Slot Attention steps; every later frame
    starts from the transition model's prediction of the previous slots and refines them `iterations` times.
    Initial slots are either `num_slots` learned vectors (`slot_init="learned"`) or drawn for every video
    from one learned Gaussian shared by all slots (`slot_init="sampled"`), which makes slots exchangeable.
    The transition is a pre-LN transformer layer as in PlaySlot (`transition_norm="pre"`) or a post-LN one as
    in the original SAVi (`"post"`), whose layer-normalised output keeps tracked slots from growing.
    """

    def __init__(
        self,
        *,
        num_slots: int,
        slot_dim: int,
        image_size: int,
        encoder_channels: int,
        encoder_layers: int,
        decoder_channels: int,
        decoder_broadcast_size: int,
        slot_mlp_dim: int,
        transition_heads: int,
        transition_mlp_dim: int,
        encoder_downsample: int = 1,
        decoder_resolution: int | None = None,
        decoder_conv_layers: int = 1,
        first_iterations: int = 3,
        iterations: int = 1,
        slot_init: str = "learned",
        transition_norm: str = "post",
    ):
        super().__init__()
        self.num_slots, self.slot_dim = num_slots, slot_dim
        self.first_iterations, self.iterations = first_iterations, iterations
        require_choice("slot_init", slot_init, SLOT_INITS)
        require_choice("transition_norm", transition_norm, TRANSITION_NORMS)
        self.slot_init = slot_init
        scale = slot_dim**-0.5
        if slot_init == "learned":
            self.initial_slots = nn.Parameter(torch.randn(num_slots, slot_dim) * scale)
        else:
            self.slot_mean = nn.Parameter(torch.randn(slot_dim) * scale)
            self.slot_log_std = nn.Parameter(torch.full((slot_dim,), math.log(scale)))
        self.encoder = ConvEncoder(image_size, encoder_channels, encoder_layers, slot_dim, encoder_downsample)
        self.corrector = SlotAttention(slot_dim, slot_dim, slot_mlp_dim)
        self.transition = TransformerLayer(
            slot_dim,
            transition_heads,
            slot_dim // transition_heads,
            transition_mlp_dim,
            norm_first=transition_norm == "pre",
        )
        self.decoder = BroadcastDecoder(
            slot_dim,
            image_size,
            decoder_channels,
            decoder_broadcast_size,
            decoder_resolution,
            decoder_conv_layers,
        )

    def encode_frame(self, frame: Tensor, prev_slots: Tensor | None = None) -> Tensor:
        return self.attend_frame(frame, prev_slots)[0]

    def attend_frame(self, frame: Tensor, prev_slots: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """The slots (B, N, D) of `frame` and the corrector's last attention (B, N, 1, h, w) over the
        encoder's feature grid: which slot each location was assigned to."""
        return self._correct(self.encoder(frame), prev_slots)

    def track_still(self, frame: Tensor, times: int, prev_slots: Tensor | None = None) -> Tensor:
        """As the base class, encoding the frame once for all `times` steps."""
        features = self.encoder(frame)
        for _ in range(times):
            prev_slots = self._correct(features, prev_slots)[0]
        return prev_slots

    def _correct(self, features: Tensor, prev_slots: Tensor | None) -> tuple[Tensor, Tensor]:
        if prev_slots is None:
            slots, attn = self.corrector(self.first_slots(features.shape[0]), features, self.first_iterations)
        else:
            slots, attn = self.corrector(self.transition(prev_slots), features, self.iterations)
        grid = self.encoder.grid_size
        return slots, attn.view(*attn.shape[:2], 1, grid, grid)

    def attend_video(self, frames: Tensor) -> tuple[Tensor, Tensor]:
        """Slots (B, T, N, D) of a clip (B, T, 3, H, W), tracked from its first frame, and the attention
        (B, T, N, 1, h, w) of each frame."""
        slots, attention, prev_slots = [], [], None
        for t in range(frames.shape[1]):
            prev_slots, attn = self.attend_frame(frames[:, t], prev_slots)
            slots.append(prev_slots)
            attention.append(attn)
        return torch.stack(slots, dim=1), torch.stack(attention, dim=1)

    def first_slots(self, batch_size: int) -> Tensor:
        """The slots (B, N, D) that Slot Attention refines on a video's first frame."""
        if self.slot_init == "learned":
            return self.initial_slots.expand(batch_size, -1, -1)
        noise = torch.randn(batch_size, self.num_slots, self.slot_dim, device=self.slot_mean.device)
        return self.slot_mean + self.slot_log_std.exp() * noise

    def decode(self, slots: Tensor) -> SceneDecoding:
        return self.decoder(slots)
