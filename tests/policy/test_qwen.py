"""The Qwen3-VL adapter on a tiny random config (nothing is downloaded)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import policy
from policy.errors import PolicyError
from policy.qwen import QwenVLBackbone
from tests.policy.conftest import small_config

IMG, VID, START, END = 290, 291, 292, 293


def tiny_qwen():
    from transformers import Qwen3VLConfig, Qwen3VLModel

    cfg = Qwen3VLConfig(
        text_config={"hidden_size": 48, "intermediate_size": 96, "num_hidden_layers": 2,
                     "num_attention_heads": 4, "num_key_value_heads": 2, "head_dim": 12,
                     "vocab_size": 300,
                     "rope_parameters": {"rope_type": "default", "rope_theta": 10000.0,
                                         "mrope_section": [2, 2, 2], "mrope_interleaved": True}},
        vision_config={"depth": 2, "hidden_size": 32, "intermediate_size": 64, "num_heads": 2,
                       "out_hidden_size": 48, "patch_size": 16, "spatial_merge_size": 2,
                       "temporal_patch_size": 2, "num_position_embeddings": 64,
                       "deepstack_visual_indexes": [0]},
        image_token_id=IMG, video_token_id=VID, vision_start_token_id=START,
        vision_end_token_id=END)
    torch.manual_seed(0)
    return Qwen3VLModel(cfg).eval()


def inputs(n_cam: int = 2):
    from transformers import Qwen2VLImageProcessorPil

    ip = Qwen2VLImageProcessorPil(patch_size=16, merge_size=2, temporal_patch_size=2,
                                  min_pixels=64 * 64, max_pixels=64 * 64)
    rng = np.random.default_rng(0)
    pics = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8) for _ in range(n_cam)]
    enc = ip(images=pics, return_tensors="pt")
    per_image = int(enc["image_grid_thw"][0].prod()) // 4  # merged 2x2 patches
    ids = []
    for _ in range(n_cam):
        ids += [START] + [IMG] * per_image + [END]
    text = [5, 17, 42, 9]
    ids = torch.tensor([ids + text + [0, 0]])
    mask = torch.ones_like(ids)
    mask[0, -2:] = 0
    return ids, mask, enc["pixel_values"], enc["image_grid_thw"], len(text)


def test_text_positions_and_hidden_size():
    bb = QwenVLBackbone(tiny_qwen())
    ids, mask, pix, grid, n_text = inputs()
    with torch.no_grad():
        vl = bb.encode_ids(ids, mask, pix, grid)
    assert bb.hidden_size == 48 and vl.tokens.shape == (1, ids.shape[1], 48)
    want = torch.zeros_like(mask, dtype=torch.bool)
    want[0, -2 - n_text : -2] = True  # the instruction, not vision tokens, not padding
    assert torch.equal(vl.text, want) and torch.equal(vl.valid, mask.bool())
    # the text hidden states see the images (grounded): other pixels, other text states
    with torch.no_grad():
        vl2 = bb.encode_ids(ids, mask, pix.flip(0), grid)
    assert (vl2.tokens[vl.text] - vl.tokens[vl.text]).abs().max() > 1e-4


def test_intent_pools_the_instruction_not_the_chat_template():
    """C_text of a templated input (eq. text_intent_pooling): the instruction's tokens,
    not the role and end-of-turn tokens around it, nor images or padding."""
    bb = QwenVLBackbone(tiny_qwen())
    IM_START, IM_END, USER, NL, PAD = 250, 251, 252, 253, 0
    instr = [5, 17, 42]
    turn = [IM_START, USER, NL, START, IMG, IMG, END, START, IMG, END, *instr, IM_END, NL]
    ids = torch.tensor([turn + [PAD, PAD], [PAD, PAD] + turn])  # right- and left-padded
    mask = (torch.arange(ids.shape[1]) < len(turn)).long().expand(2, -1).clone()
    mask[1] = mask[0].flip(0)
    got = bb.instruction_mask(ids, mask, IM_END)
    first = turn.index(END, 7) + 1
    want = torch.zeros_like(got)
    want[0, first : first + 3] = True
    want[1, 2 + first : 2 + first + 3] = True
    assert torch.equal(got, want)
    # an empty instruction marks nothing (g falls back to zeros, not the template)
    empty = [IM_START, USER, NL, START, IMG, END, IM_END, NL]
    assert not bb.instruction_mask(torch.tensor([empty]), torch.ones(1, len(empty)), IM_END).any()


def test_qwen_refuses_prompt_ids_and_names_a_missing_processor(tmp_path):
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast, Qwen2VLImageProcessorPil

    bb = QwenVLBackbone(tiny_qwen())
    images = torch.zeros(1, 2, 64, 64, 3, dtype=torch.uint8)
    with pytest.raises(PolicyError, match="'prompt' strings, not 'prompt_ids'"):
        bb(images, None, torch.ones(1, 4, dtype=torch.long), torch.ones(1, 4))
    # A saved Qwen3-VL directory with processor files: this install may lack what its
    # video processor needs (torchvision); loading then keeps the weights and says why.
    from transformers import Qwen3VLForConditionalGeneration

    Qwen3VLForConditionalGeneration(bb.model.config).save_pretrained(tmp_path)
    special = ["<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>",
               "<|image_pad|>", "<|video_pad|>"]
    tk = Tokenizer(models.WordLevel({t: i for i, t in enumerate(["<unk>", *special, "fold"])},
                                    unk_token="<unk>"))
    tk.pre_tokenizer = pre_tokenizers.WhitespaceSplit()
    PreTrainedTokenizerFast(tokenizer_object=tk, unk_token="<unk>", pad_token="<unk>",
                            additional_special_tokens=special).save_pretrained(tmp_path)
    Qwen2VLImageProcessorPil(patch_size=16, merge_size=2).save_pretrained(tmp_path)
    (tmp_path / "video_preprocessor_config.json").write_text(
        '{"video_processor_type": "Qwen3VLVideoProcessor"}')
    (tmp_path / "processor_config.json").write_text('{"processor_class": "Qwen3VLProcessor"}')
    loaded = QwenVLBackbone.from_pretrained(str(tmp_path))
    try:
        import torchvision  # noqa: F401
    except ImportError:
        assert loaded.processor is None
        with pytest.raises(PolicyError, match="no processor .*Torchvision"):
            loaded(images, ["fold"])
    else:
        assert loaded.processor is not None


def test_core_vla_on_a_qwen_backbone():
    bb = QwenVLBackbone(tiny_qwen())
    cfg = small_config(backbone="qwen3_vl", qwen_preset="qwen3_vl_4b", uses_depth=False,
                       n_modality=0)
    m = policy.CoreVLA(cfg, backbone=bb)
    assert m.dit.layers[0].conditional.cross.kv_proj.in_features == 48  # cross-attn dim
    ids, mask, pix, grid, _ = inputs()
    with torch.no_grad():
        vl = bb.encode_ids(ids, mask, pix, grid)
        prep = m.dit.prepare(vl.tokens, vl.valid, m.intent(vl), torch.zeros(1, dtype=torch.long),
                             torch.zeros(1, cfg.state_dim))
        x, routing = m.sample(prep, torch.randn(1, cfg.horizon, cfg.action_dim))
    assert x.shape == (1, cfg.horizon, cfg.action_dim) and torch.isfinite(x).all()
    assert len(routing) == len(cfg.core_layers)


def test_from_pretrained_round_trip_and_clear_error(tmp_path):
    from transformers import Qwen3VLForConditionalGeneration

    full = Qwen3VLForConditionalGeneration(tiny_qwen().config)
    full.save_pretrained(tmp_path / "qwen")
    bb = QwenVLBackbone.from_pretrained(str(tmp_path / "qwen"))
    torch.testing.assert_close(bb.model.language_model.embed_tokens.weight,
                               full.model.language_model.embed_tokens.weight)
    assert bb.processor is None
    with pytest.raises(PolicyError, match="processor"):
        bb(torch.zeros(1, 2, 64, 64, 3, dtype=torch.uint8), ["x"])
    with pytest.raises(PolicyError, match="cannot load Qwen3-VL"):
        QwenVLBackbone.from_pretrained(str(tmp_path / "empty_dir_without_weights"))


def test_paper_scale_configs_on_meta_device():
    libero = policy.count_params("core_libero", backbone=False)
    dense = policy.count_params("dense_libero", backbone=False)
    # 16 layers of hidden 1024: the CoRE DiT adds, in 4 layers, 16 experts in place of one
    # FFN, w_sel (1 x [d; d_c]) and w_e (16 x [d; d_c]) with d_c = 2560 (Qwen3-VL-4B)
    ffn = 2 * 1024 * 4096  # bias-free FFN / expert
    assert libero["experts"] == 4 * 16 * ffn
    assert libero["action_dit"] - dense["action_dit"] == 4 * 15 * ffn + 4 * 17 * (1024 + 2560)
    gr1 = policy.meta_model("core_gr1", backbone=False)
    assert len(gr1.dit.layers) == 32 and gr1.dit.layers[7].conditional.experts.w1.shape == (
        40, 2560, 10240)
    assert next(gr1.parameters()).device.type == "meta"
    aloha = policy.load_config("core_aloha")
    assert (aloha.state_dim, aloha.action_dim) == (14, 14)


def test_paper_scale_configs_match_the_appendix():
    # the routing figures' token ids: 0 state, 1-32 queries, then the action steps
    # (LIBERO 33-40, GR1 33-48); expert counts from the tables (12 + 4, 32 + 8)
    want = {"core_libero": (41, 20, 12, 4), "core_gr1": (49, 24, 32, 8),
            "core_aloha": (83, 41, 12, 4)}
    for name, (la, k, gen, mod) in want.items():
        c = policy.load_config(name)
        assert c.num_queries == 32
        assert (c.num_action_tokens, c.k_selected, c.n_general, c.n_modality) == (la, k, gen, mod)
    # matched sizes: every expert is the dense FFN's shape, so a selected token's active
    # parameters equal the dense layer's; the CoRE DiT's extra active ones are w_sel and w_e
    core, dense = policy.meta_model("core_libero", False), policy.meta_model("dense_libero", False)
    ex, ffn = core.dit.layers[1].conditional.experts, dense.dit.layers[1].conditional.ffn
    assert ex.w1.shape[1:] == ffn.fc1.weight.T.shape and ex.w2.shape[1:] == ffn.fc2.weight.T.shape

