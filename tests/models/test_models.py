"""Properties of the pure models: slot permutation equivariance, mask normalisation, causality, shapes."""

import pytest
import torch

from lerobot_slotmpc.models import (
    ActionConditionedPredictor,
    HolisticAutoencoder,
    KeyValueCache,
    SAVi,
    SlotAttention,
    SlotPolicy,
)

torch.manual_seed(0)
SLOTS, DIM, ACTIONS = 4, 16, 4


def tiny_savi(image_size=32, broadcast=8, **choices) -> SAVi:
    return SAVi(
        num_slots=SLOTS,
        slot_dim=DIM,
        image_size=image_size,
        encoder_channels=8,
        encoder_layers=2,
        decoder_channels=8,
        decoder_broadcast_size=broadcast,
        slot_mlp_dim=32,
        transition_heads=2,
        transition_mlp_dim=32,
        **choices,
    ).eval()


def tiny_predictor(**choices) -> ActionConditionedPredictor:
    return ActionConditionedPredictor(
        slot_dim=DIM,
        action_dim=ACTIONS,
        token_dim=32,
        num_layers=2,
        num_heads=2,
        head_dim=16,
        mlp_dim=64,
        **choices,
    ).eval()


def test_slot_attention_is_permutation_equivariant():
    attention = SlotAttention(DIM, 8, 32)
    slots, inputs = torch.randn(3, SLOTS, DIM), torch.randn(3, 50, 8)
    perm = torch.randperm(SLOTS)
    permuted, permuted_attn = attention(slots[:, perm], inputs, 3)
    expected, expected_attn = attention(slots, inputs, 3)
    torch.testing.assert_close(permuted, expected[:, perm])
    torch.testing.assert_close(permuted_attn, expected_attn[:, perm])


def test_slot_attention_equals_attention_over_projected_locations():
    """Slot Attention as published: keys and values of every input location, then the weighted mean."""
    attention = SlotAttention(DIM, 8, 32)
    slots, inputs = torch.randn(3, SLOTS, DIM), torch.randn(3, 50, 8)
    expected = slots
    normed = attention.norm_inputs(inputs)
    keys, values = attention.to_k(normed), attention.to_v(normed)
    for _ in range(3):
        logits = attention.to_q(attention.norm_slots(expected)) @ keys.transpose(1, 2) * attention.scale
        expected_attn = logits.softmax(dim=1)
        weights = expected_attn + attention.eps
        updates = (weights / weights.sum(dim=-1, keepdim=True)) @ values
        expected = attention.gru(updates.flatten(0, 1), expected.flatten(0, 1)).view_as(expected)
        expected = expected + attention.mlp(attention.norm_mlp(expected))
    refined, attn = attention(slots, inputs, 3)
    torch.testing.assert_close(refined, expected)
    torch.testing.assert_close(attn, expected_attn)


def test_predictor_is_permutation_equivariant():
    predictor = tiny_predictor()
    slots, actions = torch.randn(2, SLOTS, DIM), torch.randn(2, 5, ACTIONS)
    perm = torch.tensor([2, 0, 3, 1])
    torch.testing.assert_close(
        predictor.rollout(slots[:, perm], actions), predictor.rollout(slots, actions)[:, :, perm]
    )


def test_policy_prior_ignores_slot_order():
    policy = SlotPolicy(
        slot_dim=DIM, action_dim=ACTIONS, token_dim=32, num_layers=2, num_heads=2, head_dim=16, mlp_dim=64
    )
    slots = torch.randn(5, SLOTS, DIM)
    torch.testing.assert_close(policy(slots[:, torch.randperm(SLOTS)]), policy(slots))


def test_predictor_is_causal_over_time():
    predictor = tiny_predictor()
    slots, actions = torch.randn(2, SLOTS, DIM), torch.randn(2, 6, ACTIONS)
    changed = actions.clone()
    changed[:, 3:] = torch.randn(2, 3, ACTIONS)
    before, after = predictor.rollout(slots, actions), predictor.rollout(slots, changed)
    torch.testing.assert_close(before[:, :3], after[:, :3])
    assert not torch.allclose(before[:, 3:], after[:, 3:])


def test_key_value_cache_holds_every_token_fed_with_and_without_autograd():
    chunks = [torch.randn(2, 3, 4, 5) for _ in range(5)]  # more than the first buffer holds
    caches = {grad: KeyValueCache() for grad in (True, False)}
    first = {}
    for i, chunk in enumerate(chunks):
        expected = torch.cat(chunks[: i + 1], dim=2)
        for grad, cache in caches.items():
            with torch.set_grad_enabled(grad):
                keys, values = cache.extend(chunk, -chunk)
            torch.testing.assert_close(keys, expected)
            torch.testing.assert_close(values, -expected)
            first.setdefault(grad, keys)
    for keys in first.values():  # what an earlier call returned is not overwritten by later ones
        torch.testing.assert_close(keys, chunks[0])


def test_predictor_rollout_is_the_same_with_and_without_autograd():
    predictor = tiny_predictor()
    slots, actions = torch.randn(2, SLOTS, DIM), torch.randn(2, 7, ACTIONS)
    with torch.no_grad():
        cached_in_place = predictor.rollout(slots, actions)
    torch.testing.assert_close(predictor.rollout(slots, actions.requires_grad_()), cached_in_place)


def test_a_zero_initialised_predictor_holds_the_slots_still_and_can_learn():
    predictor = tiny_predictor(zero_init_head=True)
    slots, actions = torch.randn(2, SLOTS, DIM), torch.randn(2, 5, ACTIONS)
    predicted = predictor.rollout(slots, actions)
    torch.testing.assert_close(predicted, slots[:, None].expand_as(predicted), rtol=0, atol=0)
    (predicted - 1).pow(2).sum().backward()
    assert predictor.head[-1].weight.grad.abs().sum() > 0
    assert not torch.equal(tiny_predictor().rollout(slots, actions)[:, 0], slots)  # PyTorch's default init


def test_predictor_batch_elements_are_independent():
    predictor = tiny_predictor()
    slots, actions = torch.randn(3, SLOTS, DIM), torch.randn(3, 4, ACTIONS)
    joint = predictor.rollout(slots, actions)
    for i in range(3):
        torch.testing.assert_close(joint[i : i + 1], predictor.rollout(slots[i : i + 1], actions[i : i + 1]))


@pytest.mark.parametrize(
    "sizes",
    [
        {"broadcast": 8},
        {"broadcast": 32},
        {"broadcast": 32, "decoder_conv_layers": 3},
        {"broadcast": 8, "encoder_downsample": 2, "decoder_resolution": 16},
    ],
)
def test_savi_shapes_and_masks_sum_to_one(sizes):
    savi = tiny_savi(**sizes)
    frames = torch.rand(2, 3, 3, 32, 32)
    slots = savi.encode_video(frames)
    assert slots.shape == (2, 3, SLOTS, DIM)
    decoded = savi.decode(slots)
    assert decoded.image.shape == (2, 3, 3, 32, 32)
    assert decoded.slot_rgb.shape == (2, 3, SLOTS, 3, 32, 32)
    torch.testing.assert_close(decoded.slot_masks.sum(dim=2), torch.ones(2, 3, 1, 32, 32))


def test_decoder_conv_layers_are_stride_one_5x5_convolutions_after_the_upsampling():
    convs = [
        m for m in tiny_savi(broadcast=8, decoder_conv_layers=3).decoder.cnn if type(m) is torch.nn.Conv2d
    ]
    assert [(c.kernel_size, c.stride) for c in convs] == [((5, 5), (1, 1))] * 3 + [((1, 1), (1, 1))]


def test_savi_tracks_slots_recursively():
    """Encoding a clip equals encoding its frames one at a time, feeding each frame's slots to the next."""
    savi = tiny_savi()
    frames = torch.rand(2, 3, 3, 32, 32)
    slots, stepwise = savi.encode_video(frames), None
    for t in range(3):
        stepwise = savi.encode_frame(frames[:, t], stepwise)
        torch.testing.assert_close(slots[:, t], stepwise)


def test_sampled_slot_init_draws_exchangeable_slots_and_learns_their_gaussian():
    savi = tiny_savi(slot_init="sampled")
    first = savi.first_slots(2)
    assert first.shape == (2, SLOTS, DIM)
    assert not torch.allclose(first[0], first[1]) and not torch.allclose(first[:, 0], first[:, 1])
    savi.decode(savi.encode_frame(torch.rand(2, 3, 32, 32))).image.sum().backward()
    assert savi.slot_mean.grad.abs().sum() > 0 and savi.slot_log_std.grad.abs().sum() > 0


@pytest.mark.parametrize(
    ("field", "value", "choices"),
    [("slot_init", "gaussian", "learned, sampled"), ("transition_norm", "mid", "pre, post")],
)
def test_unknown_savi_choice_is_a_clear_error(field, value, choices):
    with pytest.raises(ValueError, match=f"{field} '{value}'.*{choices}"):
        tiny_savi(**{field: value})


def test_post_ln_transition_normalises_what_it_passes_on_and_pre_ln_does_not():
    slots = 100 * torch.randn(2, SLOTS, DIM)
    with torch.no_grad():
        post, pre = (tiny_savi(transition_norm=norm).transition(slots) for norm in ("post", "pre"))
    torch.testing.assert_close(post.mean(-1), torch.zeros(2, SLOTS), atol=1e-4, rtol=0)
    torch.testing.assert_close(post.std(-1, unbiased=False), torch.ones(2, SLOTS), atol=1e-3, rtol=0)
    assert pre.norm(dim=-1).mean() > 10 * post.norm(dim=-1).mean()


def test_broadcast_size_must_divide_the_image():
    with pytest.raises(ValueError, match="power of two"):
        tiny_savi(image_size=32, broadcast=12)


@pytest.mark.parametrize(
    ("sizes", "message"),
    [
        ({"encoder_downsample": 3}, "encoder downsample must be a power of two"),
        ({"encoder_downsample": 8}, "needs at least 3 encoder layers"),
        ({"decoder_resolution": 64}, "exceeds the image size"),
    ],
)
def test_encoder_downsample_and_decoder_resolution_are_checked(sizes, message):
    with pytest.raises(ValueError, match=message):
        tiny_savi(**sizes)


def test_encoder_downsample_gives_slot_attention_a_quarter_of_the_locations():
    savi = tiny_savi(encoder_downsample=2)
    assert savi.encoder(torch.rand(1, 3, 32, 32)).shape == (1, 16 * 16, DIM)


def test_autoencoder_presents_one_holistic_slot():
    model = HolisticAutoencoder(latent_dim=24, image_size=32, channels=8)
    frames = torch.rand(2, 3, 3, 32, 32)
    latents = model.encode_video(frames)
    assert latents.shape == (2, 3, 1, 24)
    decoded = model.decode(latents)
    assert decoded.image.shape == (2, 3, 3, 32, 32)
    torch.testing.assert_close(decoded.slot_masks.sum(dim=2), torch.ones(2, 3, 1, 32, 32))
