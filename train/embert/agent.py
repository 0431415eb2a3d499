"""Step logic over the reference network: the same session semantics as model/ (DESIGN §3)."""
import torch

from .model import EmBERT


class ReferenceSession:
    def __init__(self, model: EmBERT, tokenizer, goal, instructions):
        c = model.c
        self.model = model
        self.instructions = list(instructions) + ["stop."]
        self.tokens = [tokenizer.encode_pair(goal, ins) for ins in self.instructions]
        self.cls_id = tokenizer.cls
        self.instruction = 0
        self.cache_instruction = -1
        self.cache = None
        self.prev_action = c.num_actions  # START
        self.step_count = 0
        hd = c.decoder_heads * c.decoder_head_dim
        self.mem_kv = [(torch.zeros(1, c.decoder_mem_len, hd), torch.zeros(1, c.decoder_mem_len, hd))
                       for _ in range(c.decoder_layers)]

    def step(self, feats, mask, r_ks=None):
        """feats [N, d_f], mask [N]. Returns a dict of outputs like model::StepOutput."""
        m, c = self.model, self.model.c
        if self.cache_instruction != self.instruction:
            ids, types = self.tokens[self.instruction]
            self.cache = m.language_pass(torch.tensor([ids]), torch.tensor([types]))
            self.cache_instruction = self.instruction
        if r_ks is None:
            r_ks = m.decoder_r_ks()
        hs = m.visual_pass(self.cache, torch.tensor([[self.cls_id]]), feats[None], mask[None])
        h_t = hs[:, 0] * self.cache["sep"]                                  # [1, h]
        dec, self.mem_kv = m.state_encoder.step(torch.tensor([self.prev_action]), h_t,
                                                 self.mem_kv, r_ks, filled=min(self.step_count, c.decoder_mem_len))
        out = m.heads(dec, hs[:, 1:], mask[None])
        out = {k: v[0] for k, v in out.items()}
        out["state"] = h_t[0]
        if c.object_tags > 0:  # each detection's likeliest tag class, -1 in empty slots (StepOutput.object_tags)
            tags = torch.argmax(m.embert.bert.tag_classifier(feats), dim=-1)
            out["object_tags"] = torch.where(mask > 0, tags, torch.full_like(tags, -1))
        out["instruction_index"] = self.instruction
        action = int(torch.argmax(out["action_logits"]))
        out["action"] = action
        prob = torch.sigmoid(out["next_instruction_logit"]).item()
        advanced = prob > c.next_instruction_threshold and self.instruction < len(self.instructions) - 1
        out["advanced"] = advanced
        if advanced:
            self.instruction += 1
        self.prev_action = action
        self.step_count += 1
        return out
