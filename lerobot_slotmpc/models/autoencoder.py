"""The non-object-centric ablation: a convolutional auto-encoder whose scene latent is one holistic vector."""

import torch
from torch import Tensor, nn

from .blocks import SceneDecoding, SceneModel, downsampling_encoder, num_halvings_to_4x4


class HolisticAutoencoder(SceneModel):
    """Conv auto-encoder presenting its single latent as one "slot", so the rest of Slot-MPC is unchanged.

    Stride-2 convolutions take the image down to 4x4, a linear layer gives the latent; the decoder mirrors it.
    Frames are encoded independently (`prev_slots` is ignored).
    """

    def __init__(self, *, latent_dim: int, image_size: int, channels: int):
        super().__init__()
        self.num_slots, self.slot_dim = 1, latent_dim
        self.encoder = downsampling_encoder(3, channels, image_size, latent_dim)
        num_upsamples = num_halvings_to_4x4(image_size)
        up: list[nn.Module] = []
        for i in range(num_upsamples):
            last = i == num_upsamples - 1
            up += [nn.ConvTranspose2d(channels, 3 if last else channels, 4, stride=2, padding=1)]
            up += [] if last else [nn.ReLU()]
        self.decoder = nn.Sequential(
            nn.Linear(latent_dim, channels * 16), nn.Unflatten(-1, (channels, 4, 4)), *up
        )

    def encode_frame(self, frame: Tensor, prev_slots: Tensor | None = None) -> Tensor:
        return self.encoder(frame)[:, None]

    def decode(self, slots: Tensor) -> SceneDecoding:
        image = self.decoder(slots.flatten(0, -2))
        image = image.view(*slots.shape[:-2], *image.shape[1:])
        return SceneDecoding(image, image[..., None, :, :, :], torch.ones_like(image[..., None, :1, :, :]))
