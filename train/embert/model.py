"""The EmBERT network in PyTorch, with the released checkpoint's parameter names (DESIGN §3).

Inference is split the way model/ does it: a language pass per instruction whose per-layer text
keys/values are cached, a visual pass over [CLS; objects] per step, and a TransformerXL-style
decoder step that caches each layer's projected memory keys/values.
"""
import math

import torch
from torch import nn
from torch.nn import functional as F


class BertEmbeddings(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.word_embeddings = nn.Embedding(c.vocab_size, c.hidden_size)
        self.position_embeddings = nn.Embedding(c.max_position_embeddings, c.hidden_size)
        self.token_type_embeddings = nn.Embedding(c.type_vocab_size, c.hidden_size)
        self.LayerNorm = nn.LayerNorm(c.hidden_size, eps=c.layer_norm_eps)

    def forward(self, input_ids, token_type_ids):
        # [B, L] -> [B, L, h]
        pos = torch.arange(input_ids.shape[1], device=input_ids.device)[None, :]
        x = (self.word_embeddings(input_ids) + self.position_embeddings(pos) +
             self.token_type_embeddings(token_type_ids))
        return self.LayerNorm(x)


class BertSelfAttention(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.heads = c.num_attention_heads
        self.query = nn.Linear(c.hidden_size, c.hidden_size)
        self.key = nn.Linear(c.hidden_size, c.hidden_size)
        self.value = nn.Linear(c.hidden_size, c.hidden_size)


class BertSelfOutput(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dense = nn.Linear(c.hidden_size, c.hidden_size)
        self.LayerNorm = nn.LayerNorm(c.hidden_size, eps=c.layer_norm_eps)


class BertAttention(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.self = BertSelfAttention(c)
        self.output = BertSelfOutput(c)


class BertIntermediate(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dense = nn.Linear(c.hidden_size, c.intermediate_size)


class BertOutput(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dense = nn.Linear(c.intermediate_size, c.hidden_size)
        self.LayerNorm = nn.LayerNorm(c.hidden_size, eps=c.layer_norm_eps)


class BertLayer(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.attention = BertAttention(c)
        self.intermediate = BertIntermediate(c)
        self.output = BertOutput(c)

    def forward(self, x, k, v, mask_add):
        """x [B, Nq, h] queries; k, v [B, Nk, h] keys/values; mask_add [B, Nk] additive."""
        att = self.attention.self
        b, nq, h = x.shape
        nh = att.heads
        dh = h // nh
        q = att.query(x).view(b, nq, nh, dh).transpose(1, 2)    # [B, nh, Nq, dh]
        kh = k.view(b, -1, nh, dh).transpose(1, 2)               # [B, nh, Nk, dh]
        vh = v.view(b, -1, nh, dh).transpose(1, 2)
        scores = torch.matmul(q, kh.transpose(-1, -2)) / math.sqrt(dh) + mask_add[:, None, None, :]
        ctx = torch.matmul(torch.softmax(scores, dim=-1), vh)    # [B, nh, Nq, dh]
        ctx = ctx.transpose(1, 2).reshape(b, nq, h)
        x = self.attention.output.LayerNorm(x + self.attention.output.dense(ctx))
        inner = F.gelu(self.intermediate.dense(x))
        return self.output.LayerNorm(x + self.output.dense(inner))


class BertEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.layer = nn.ModuleList([BertLayer(c) for _ in range(c.num_hidden_layers)])


class EmbertBert(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.embeddings = BertEmbeddings(c)
        self.encoder = BertEncoder(c)
        self.img_projection = nn.Linear(c.object_feature_dim, c.img_projection_dim)
        self.img_embedding = nn.Linear(c.img_projection_dim, c.hidden_size)
        if c.object_tags > 0:
            # fixed after fitting (embert.tags): class logits from the detection's features
            self.tag_classifier = nn.Linear(c.object_feature_dim, c.object_tags)
            self.tag_embedding = nn.Linear(c.object_tags, c.hidden_size, bias=False)


class BertPredictionHeadTransform(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dense = nn.Linear(c.hidden_size, c.hidden_size)
        self.LayerNorm = nn.LayerNorm(c.hidden_size, eps=c.layer_norm_eps)


class VisualRegionClassifier(nn.Module):
    """Training only: predicts each region's object class."""

    def __init__(self, c):
        super().__init__()
        self.transform = BertPredictionHeadTransform(c)
        self.decoder = nn.Linear(c.hidden_size, c.num_object_classes)

    def forward(self, x):
        t = self.transform.LayerNorm(F.gelu(self.transform.dense(x)))
        return self.decoder(t)


class EmbertEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.bert = EmbertBert(c)
        if c.num_object_classes > 0:
            self.visual_cls = VisualRegionClassifier(c)


class AdaptiveEmbedding(nn.Module):
    """Previous-action embedding: table, projection to hidden, scale by sqrt(hidden)."""

    def __init__(self, c):
        super().__init__()
        self.emb_layers = nn.ModuleList([
            nn.Embedding(c.num_actions + 2, c.action_embedding_dim),
            nn.Linear(c.action_embedding_dim, c.hidden_size, bias=False)])
        self.scale = c.hidden_size ** 0.5

    def forward(self, a):
        return self.emb_layers[1](self.emb_layers[0](a)) * self.scale


class RelPartialLearnableMultiHeadAttn(nn.Module):
    def __init__(self, c):
        super().__init__()
        d, nh, dh = c.hidden_size, c.decoder_heads, c.decoder_head_dim
        self.nh, self.dh = nh, dh
        self.q_net = nn.Linear(d, nh * dh, bias=False)
        self.kv_net = nn.Linear(d, 2 * nh * dh, bias=False)
        self.o_net = nn.Linear(nh * dh, d, bias=False)
        self.r_net = nn.Linear(d, nh * dh, bias=False)
        self.r_w_bias = nn.Parameter(torch.zeros(nh, dh))
        self.r_r_bias = nn.Parameter(torch.zeros(nh, dh))
        self.layer_norm = nn.LayerNorm(d, eps=c.decoder_layer_norm_eps)

    def forward(self, x, k, v, r_k, mask_add):
        """x [B, d] one query per session; k, v [B, klen, nh*dh]; r_k [klen, nh*dh] for the
        distances klen-1..0; mask_add [klen] additive. Returns [B, d]."""
        b = x.shape[0]
        q = self.q_net(x).view(b, self.nh, self.dh)                     # [B, nh, dh]
        kh = k.view(b, -1, self.nh, self.dh)                             # [B, klen, nh, dh]
        vh = v.view(b, -1, self.nh, self.dh)
        rh = r_k.view(-1, self.nh, self.dh)                              # [klen, nh, dh]
        ac = torch.einsum("bnd,bjnd->bnj", q + self.r_w_bias, kh)        # [B, nh, klen]
        bd = torch.einsum("bnd,jnd->bnj", q + self.r_r_bias, rh)
        score = (ac + bd) * (1.0 / math.sqrt(self.dh)) + mask_add
        prob = torch.softmax(score, dim=-1)
        vec = torch.einsum("bnj,bjnd->bnd", prob, vh).reshape(b, self.nh * self.dh)
        return self.layer_norm(x + self.o_net(vec))


class PositionwiseFF(nn.Module):
    def __init__(self, c):
        super().__init__()
        d, inner = c.hidden_size, c.decoder_inner_size
        self.CoreNet = nn.Sequential(nn.Linear(d, inner), nn.ReLU(inplace=True), nn.Dropout(0.0),
                                     nn.Linear(inner, d), nn.Dropout(0.0))
        self.layer_norm = nn.LayerNorm(d, eps=c.decoder_layer_norm_eps)

    def forward(self, x):
        return self.layer_norm(x + self.CoreNet(x))


class RelPartialLearnableDecoderLayer(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dec_attn = RelPartialLearnableMultiHeadAttn(c)
        self.pos_ff = PositionwiseFF(c)


class StateEncoder(nn.Module):
    """TransformerXL-style decoder: the action stream attends over [state memory; h_t]."""

    def __init__(self, c):
        super().__init__()
        self.c = c
        self.word_emb = AdaptiveEmbedding(c)
        self.layers = nn.ModuleList([RelPartialLearnableDecoderLayer(c)
                                     for _ in range(c.decoder_layers)])
        d = c.hidden_size
        self.register_buffer("inv_freq", 1.0 / (10000 ** (torch.arange(0.0, d, 2.0) / d)),
                             persistent=False)

    def pos_emb(self, klen):
        # sinusoids for distances klen-1 .. 0: [klen, d] = [sin | cos]
        pos = torch.arange(klen - 1, -1, -1.0, device=self.inv_freq.device)
        inp = torch.outer(pos, self.inv_freq)
        return torch.cat([inp.sin(), inp.cos()], dim=-1)

    def step(self, prev_action, h_t, mem_kv, r_ks, filled=None):
        """prev_action [B] long; h_t [B, d]; mem_kv: per layer (K, V) [B, mem_len, nh*dh], oldest
        first; r_ks: per layer r_net(pos_emb(mem_len + 1)); filled: how many of the memory's
        newest slots hold states (the rest are the initial zeros), which
        c.decoder_mask_empty_memory masks. Returns (output [B, d], new mem_kv)."""
        x = self.word_emb(prev_action)
        klen = self.c.decoder_mem_len + 1
        # same_length: the query sees the mem_len most recent of the klen keys
        mask_add = torch.zeros(klen)
        first = klen - self.c.decoder_mem_len
        if self.c.decoder_mask_empty_memory and filled is not None:
            first = max(first, klen - 1 - filled)
        mask_add[:first] = float("-inf")
        new_mem = []
        for layer, (km, vm), r_k in zip(self.layers, mem_kv, r_ks):
            k_new, v_new = layer.dec_attn.kv_net(h_t).chunk(2, dim=-1)   # [B, nh*dh] each
            k = torch.cat([km, k_new[:, None]], dim=1)                     # [B, klen, nh*dh]
            v = torch.cat([vm, v_new[:, None]], dim=1)
            x = layer.dec_attn(x, k, v, r_k, mask_add)
            x = layer.pos_ff(x)
            new_mem.append((k[:, 1:], v[:, 1:]))
        return x, new_mem


class FeedForwardHead(nn.Module):
    """Linear(h, h) -> GELU -> Linear(h, out)."""

    def __init__(self, h, out):
        super().__init__()
        self._linear_layers = nn.ModuleList([nn.Linear(h, h), nn.Linear(h, out)])

    def forward(self, x):
        return self._linear_layers[1](F.gelu(self._linear_layers[0](x)))


class EmBERT(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        h = c.hidden_size
        self.embert = EmbertEncoder(c)
        self.state_encoder = StateEncoder(c)
        self.condition_hidden = nn.Linear(h, h)
        self.actor = FeedForwardHead(h, c.num_actions)
        self.start_instr_predictor = FeedForwardHead(h, 1)
        self.obj_scorer = FeedForwardHead(h, 1)
        if c.has_receptacle_scorer:
            self.nav_receptacle_scorer = FeedForwardHead(h, 1)
        if c.actor_reads_target:
            self.target_actor = FeedForwardHead(h, c.num_actions)

    # language pass: once per instruction
    def language_pass(self, input_ids, token_type_ids):
        """input_ids, token_type_ids [1, L]. Returns a cache: per-layer (K, V) [1, L-1, h] of text
        rows 1..L-1, and the final state of the last [SEP] row [1, h]."""
        bert = self.embert.bert
        x = bert.embeddings(input_ids, token_type_ids)
        mask = torch.zeros(1, x.shape[1])
        kv = []
        for layer in bert.encoder.layer:
            att = layer.attention.self
            k, v = att.key(x), att.value(x)
            kv.append((k[:, 1:], v[:, 1:]))
            x = layer(x, k, v, mask)
        return {"kv": kv, "sep": x[:, -1]}

    def embed_objects(self, feats):
        """[B, N, d_f] -> [B, N, h]"""
        bert = self.embert.bert
        x = bert.img_embedding(bert.img_projection(feats))
        if self.c.object_tags > 0:
            x = x + bert.tag_embedding(torch.softmax(bert.tag_classifier(feats), dim=-1))
        return x

    def visual_pass(self, cache, cls_ids, feats, obj_mask):
        """feats [1, N, d_f], obj_mask [1, N] (1 real, 0 empty). Returns [1, 1+N, h]."""
        bert = self.embert.bert
        cls = bert.embeddings(cls_ids, torch.zeros_like(cls_ids))       # [1, 1, h]
        x = torch.cat([cls, self.embed_objects(feats)], dim=1)          # [1, 1+N, h]
        n_text = cache["kv"][0][0].shape[1]
        mask = torch.cat([torch.ones(1, 1 + n_text), obj_mask], dim=1)
        mask_add = (1.0 - mask) * -10000.0
        for layer, (kt, vt) in zip(bert.encoder.layer, cache["kv"]):
            att = layer.attention.self
            kq, vq = att.key(x), att.value(x)
            k = torch.cat([kq[:, :1], kt, kq[:, 1:]], dim=1)            # [CLS; text; objects]
            v = torch.cat([vq[:, :1], vt, vq[:, 1:]], dim=1)
            x = layer(x, k, v, mask_add)
        return x

    def decoder_r_ks(self):
        pe = self.state_encoder.pos_emb(self.c.decoder_mem_len + 1)
        return [layer.dec_attn.r_net(pe) for layer in self.state_encoder.layers]

    def heads(self, dec_out, obj_states, obj_mask):
        """dec_out [B, h]; obj_states [B, N, h]. Padded slots get -inf object logits."""
        stateful, neg, object_logits = self._scored_objects(dec_out, obj_states, obj_mask)
        out = {"action_logits": self._actions(dec_out, object_logits, obj_states, obj_mask),
               "object_logits": object_logits,
               "next_instruction_logit": self.start_instr_predictor(dec_out).squeeze(-1)}
        if self.c.has_receptacle_scorer:
            out["receptacle_logits"] = self.nav_receptacle_scorer(stateful).squeeze(-1) + neg
        return out

    def action_logits(self, dec_out, obj_states, obj_mask):
        """heads(...)["action_logits"] alone: the actor, and with actor_reads_target the object
        scorer it reads (not the receptacle and next-instruction heads)."""
        if not self.c.actor_reads_target:
            return self.actor(dec_out)
        _, _, object_logits = self._scored_objects(dec_out, obj_states, obj_mask)
        return self._actions(dec_out, object_logits, obj_states, obj_mask)

    def _scored_objects(self, dec_out, obj_states, obj_mask):
        """(stateful rows c * H_obj [B, N, h], the padding's additive -inf [B, N], object logits)."""
        c = self.condition_hidden(dec_out)                               # [B, h]
        stateful = c[:, None, :] * obj_states                            # [B, N, h]
        neg = torch.where(obj_mask > 0, torch.zeros_like(obj_mask), torch.full_like(obj_mask, float("-inf")))
        return stateful, neg, self.obj_scorer(stateful).squeeze(-1) + neg

    def _actions(self, dec_out, object_logits, obj_states, obj_mask):
        actions = self.actor(dec_out)
        if self.c.actor_reads_target:
            actions = actions + self.target_actor(target_row(object_logits, obj_states, obj_mask))
        return actions


def target_row(object_logits, obj_states, obj_mask):
    """actor_reads_target's input: the object rows pooled by the object scorer's softmax over the
    real detections, [B, h]; zeros for a step with none. The weights are detached, so the action
    loss trains what the actor reads from the chosen row, not which row the scorer chooses (L_O
    and L_NAV train that)."""
    real = obj_mask > 0
    p = torch.softmax(object_logits.masked_fill(~real, -1e30), dim=-1) * real
    return torch.einsum("bn,bnh->bh", p.detach(), obj_states)


def build_uninitialized(c):
    """EmBERT(c) without torch's default initialisation (slow at full size), for callers that
    overwrite every parameter."""
    saved = nn.Linear.reset_parameters, nn.Embedding.reset_parameters
    nn.Linear.reset_parameters = lambda self: None
    nn.Embedding.reset_parameters = lambda self: None
    try:
        return EmBERT(c)
    finally:
        nn.Linear.reset_parameters, nn.Embedding.reset_parameters = saved


def init_weights(model, std=0.02):
    """The released implementation's initialisation, for training from scratch: BERT's
    (every Linear and Embedding weight normal(0, std), biases 0, LayerNorm 1 and 0) and
    TransformerXL's (the same, and r_w_bias / r_r_bias normal(0, std)), std 0.02 in both.
    torch's defaults differ most in the previous-action table: nn.Embedding draws normal(0, 1),
    and with the projection and the sqrt(hidden) scale the action embedding then has a standard
    deviation of 6.7 in the small model's decoder residual stream, against 0.34 for the
    attention over unit-scale states, so after the post-LayerNorm the policy hears the previous action and
    hardly the observation (docs/results.md, session 6). Draws from torch's global generator,
    so torch.manual_seed decides them."""
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, (nn.Linear, nn.Embedding)):
                mod.weight.normal_(0.0, std)
                if getattr(mod, "bias", None) is not None:
                    mod.bias.zero_()
            elif isinstance(mod, nn.LayerNorm):
                mod.weight.fill_(1.0)
                mod.bias.zero_()
            elif isinstance(mod, RelPartialLearnableMultiHeadAttn):
                mod.r_w_bias.normal_(0.0, std)
                mod.r_r_bias.normal_(0.0, std)


def random_init(model, seed):
    """Deterministic random weights (uniform, which is fast, scaled to the std given): matrices
    with std 1/sqrt(fan_in), small random biases and LayerNorm offsets so that every parameter
    matters in parity checks."""
    g = torch.Generator().manual_seed(seed)

    def uniform_(p, mean, std):
        a = std * math.sqrt(3.0)
        p.uniform_(-a, a, generator=g).add_(mean)

    with torch.no_grad():
        for name, p in sorted(model.named_parameters()):
            if name.endswith("LayerNorm.weight") or name.endswith("layer_norm.weight"):
                uniform_(p, 1.0, 0.1)
            elif name.endswith("bias") and p.dim() == 1:
                uniform_(p, 0.0, 0.05)
            elif "embeddings" in name or "emb_layers.0" in name:
                uniform_(p, 0.0, 0.5)
            elif name.endswith("r_w_bias") or name.endswith("r_r_bias"):
                uniform_(p, 0.0, 0.1)
            else:
                uniform_(p, 0.0, 1.0 / math.sqrt(p.shape[-1]))
