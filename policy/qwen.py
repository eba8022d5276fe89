"""Qwen3-VL as the vision-language backbone, through Hugging Face transformers.

The paper's backbone (Qwen3-VL-4B-Instruct). Z_vl is the language model's last hidden
state over the interleaved image + instruction sequence; C_text is the instruction's
tokens (after the last image, before the chat template closes the user turn), read from
the input ids, so g pools the instruction and not the template's role tokens; the
cross-attention dim is the text hidden size. Weights come from `from_pretrained` (a local
directory or a hub id already in the Hugging Face cache); nothing here downloads in
tests, which build the model from a tiny random `Qwen3VLConfig`.
"""

from __future__ import annotations

import torch
from torch import nn

from policy.backbone import VLOutput
from policy.configs import PolicyConfig
from policy.errors import PolicyError

# Qwen3-VL-4B-Instruct's architecture (its config.json), for meta-device parameter counts.
PRESETS = {
    "qwen3_vl_4b": {
        "text_config": {"hidden_size": 2560, "intermediate_size": 9728, "num_hidden_layers": 36,
                        "num_attention_heads": 32, "num_key_value_heads": 8, "head_dim": 128,
                        "vocab_size": 151936, "max_position_embeddings": 262144,
                        "rope_parameters": {"rope_type": "default", "rope_theta": 5000000.0,
                                            "mrope_section": [24, 20, 20],
                                            "mrope_interleaved": True}},
        "vision_config": {"depth": 24, "hidden_size": 1024, "intermediate_size": 4096,
                          "num_heads": 16, "out_hidden_size": 2560, "patch_size": 16,
                          "spatial_merge_size": 2, "temporal_patch_size": 2,
                          "num_position_embeddings": 2304,
                          "deepstack_visual_indexes": [5, 11, 17]},
        "tie_word_embeddings": True,
    },
}


class QwenVLBackbone(nn.Module):
    def __init__(self, model: nn.Module, processor=None, cameras: tuple[str, ...] = (),
                 no_processor: str = "it was built without one"):
        super().__init__()
        self.model = model  # transformers Qwen3VLModel (no LM head: we need hidden states)
        self.processor = processor
        self.no_processor = no_processor  # why processor is None, for forward's error
        self.cameras = cameras
        c = model.config
        self.hidden_size = c.text_config.hidden_size
        self.vision_ids = (c.image_token_id, c.video_token_id, c.vision_start_token_id,
                           c.vision_end_token_id)

    # ---- construction
    @classmethod
    def from_config(cls, cfg: PolicyConfig) -> QwenVLBackbone:
        """Pretrained weights from cfg.backbone_path; on the meta device, the preset shape."""
        if torch.empty(0).device.type == "meta" or not cfg.backbone_path:
            return cls.from_preset(cfg.qwen_preset, cfg.cameras)
        return cls.from_pretrained(cfg.backbone_path, cfg.cameras)

    @classmethod
    def from_preset(cls, preset: str, cameras: tuple[str, ...] = ()) -> QwenVLBackbone:
        from transformers import Qwen3VLConfig, Qwen3VLModel

        if preset not in PRESETS:
            raise PolicyError(f"unknown qwen_preset '{preset}': choose one of {', '.join(PRESETS)}")
        return cls(Qwen3VLModel(Qwen3VLConfig(**PRESETS[preset])), None, cameras)

    @classmethod
    def from_pretrained(cls, path: str, cameras: tuple[str, ...] = (),
                        dtype: torch.dtype | None = None) -> QwenVLBackbone:
        from transformers import AutoProcessor, Qwen3VLForConditionalGeneration

        try:
            # local_files_only: nothing is ever downloaded at run time
            full = Qwen3VLForConditionalGeneration.from_pretrained(
                path, dtype=dtype, local_files_only=True)
        except OSError as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise PolicyError(
                f"cannot load Qwen3-VL from '{path}' ({first}): give a local directory with "
                "the weights, or a hub id already in the Hugging Face cache"
            ) from None
        try:
            processor, why = AutoProcessor.from_pretrained(path, local_files_only=True), ""
        except (OSError, ValueError, TypeError, ImportError) as e:
            # weights only, or a processor this install cannot build (its video processor
            # needs torchvision): encode_ids still works; forward says what is missing
            text = str(e).strip()
            processor, why = None, text.split(". ")[0].splitlines()[0] if text else type(e).__name__
        return cls(full.model, processor, cameras, f"AutoProcessor failed: {why}")

    # ---- encoding
    def text_mask(self, input_ids: torch.Tensor, attention_mask: torch.Tensor) -> torch.Tensor:
        """Every real token that is not a vision token: C_text of a bare tokenized input."""
        vision = torch.isin(input_ids, torch.tensor(self.vision_ids, device=input_ids.device))
        return attention_mask.bool() & ~vision

    def instruction_mask(self, input_ids: torch.Tensor, attention_mask: torch.Tensor,
                         end_id: int) -> torch.Tensor:
        """C_text of a chat-templated input: the real tokens after the last vision-end token
        and before the first `end_id` (the template's end of turn) that follows it."""
        L = input_ids.shape[1]
        pos = torch.arange(L, device=input_ids.device).expand_as(input_ids)
        vision_end = self.model.config.vision_end_token_id
        start = torch.where(input_ids == vision_end, pos, -1).amax(1, keepdim=True)
        stop = torch.where((input_ids == end_id) & (pos > start), pos, L).amin(1, keepdim=True)
        return attention_mask.bool() & (pos > start) & (pos < stop)

    def encode_ids(self, input_ids: torch.Tensor, attention_mask: torch.Tensor,
                   pixel_values: torch.Tensor | None = None,
                   image_grid_thw: torch.Tensor | None = None,
                   text: torch.Tensor | None = None) -> VLOutput:
        """Z_vl of tokenized inputs; `text` marks C_text (default: `text_mask`)."""
        c = self.model.config
        # modality type per token (0 text, 1 image, 2 video), as the processor makes it:
        # M-RoPE needs it to place image tokens on their 2-D grid
        types = ((input_ids == c.image_token_id).long()
                 + 2 * (input_ids == c.video_token_id).long())
        out = self.model(input_ids=input_ids, attention_mask=attention_mask,
                         pixel_values=pixel_values, image_grid_thw=image_grid_thw,
                         mm_token_type_ids=types)
        if text is None:
            text = self.text_mask(input_ids, attention_mask)
        return VLOutput(out.last_hidden_state, attention_mask.bool(), text)

    def forward(self, images: torch.Tensor, prompts: list[str] | None = None,
                ids: torch.Tensor | None = None, id_mask: torch.Tensor | None = None) -> VLOutput:
        """images uint8 [B, n_cam, S, S, 3] + prompts, through the model's own processor.

        Prompts must be text: the processor tokenizes them around the image tokens, so ids
        from another tokenizer (a dataset's `prompt_ids`) cannot stand in for them."""
        if prompts is None and ids is not None:
            raise PolicyError("the Qwen3-VL backbone takes the instruction as text: give "
                              "'prompt' strings, not 'prompt_ids' (its processor tokenizes them)")
        if self.processor is None:
            raise PolicyError(f"this Qwen3-VL backbone has no processor ({self.no_processor}): "
                              "load it with from_pretrained from a directory that holds its "
                              "processor files (with torchvision installed), or call encode_ids "
                              "with tokenized inputs")
        content = [{"type": "image"} for _ in range(images.shape[1])]
        texts, pics = [], []
        for b, prompt in enumerate(prompts or [""] * images.shape[0]):
            msg = [{"role": "user", "content": [*content, {"type": "text", "text": prompt}]}]
            texts.append(self.processor.apply_chat_template(msg, tokenize=False))
            pics.append([im.numpy() for im in images[b]])
        enc = self.processor(text=texts, images=pics, return_tensors="pt", padding=True)
        dev = images.device
        ids, mask = enc["input_ids"].to(dev), enc["attention_mask"].to(dev)
        end = self.processor.tokenizer.convert_tokens_to_ids("<|im_end|>")
        return self.encode_ids(ids, mask, enc["pixel_values"].to(dev),
                               enc["image_grid_thw"].to(dev), self.instruction_mask(ids, mask, end))
