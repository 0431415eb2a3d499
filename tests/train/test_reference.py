"""Checks of the PyTorch reference in train/embert: file format, tokenizer, features, decoder
caching against a direct TransformerXL computation, make-random-model and the converter."""
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))

import torch  # noqa: E402

from embert import safetensors_io  # noqa: E402
from embert.agent import ReferenceSession  # noqa: E402
from embert.config import sized  # noqa: E402
from embert.convert import convert, extract_state_dict  # noqa: E402
from embert.features import object_features  # noqa: E402
from embert.make_random_model import make  # noqa: E402
from embert.model import EmBERT, random_init  # noqa: E402
from embert.model_folder import build_vocab, load_folder  # noqa: E402
from embert.tokenizer import Tokenizer, basic_tokenize  # noqa: E402

torch.set_num_threads(1)


class SafetensorsTest(unittest.TestCase):
    def test_round_trip_and_layout(self):
        t = {"a": torch.arange(6, dtype=torch.float32).reshape(2, 3),
             "b": torch.tensor([1.5, -2.0], dtype=torch.float16),
             "c": torch.tensor([3.0, 0.25], dtype=torch.bfloat16)}
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "x.safetensors")
            safetensors_io.save(t, path, metadata={"k": "v"})
            back, meta = safetensors_io.load(path)
            with open(path, "rb") as f:
                n = int.from_bytes(f.read(8), "little")
        self.assertEqual(meta, {"k": "v"})
        self.assertEqual((8 + n) % 8, 0)  # data buffer aligned
        for k in t:
            self.assertEqual(back[k].dtype, t[k].dtype)
            self.assertTrue(torch.equal(back[k], t[k]))

    def test_mapped_load_reads_what_load_reads_and_refuses_offsets_past_the_file(self):
        t = {"f32": torch.arange(6, dtype=torch.float32).reshape(2, 3),
             "f16": torch.tensor([1.5, -2.0], dtype=torch.float16),
             "bf16": torch.tensor([3.0, 0.25], dtype=torch.bfloat16),
             "i64": torch.tensor([[7, -8]], dtype=torch.int64),
             "empty": torch.zeros(0, 4, dtype=torch.float16)}
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "x.safetensors")
            safetensors_io.save(t, path, metadata={"k": "v"})
            back, meta = safetensors_io.load_mapped(path)
            self.assertEqual(meta, {"k": "v"})
            for k in t:
                self.assertEqual(back[k].dtype, t[k].dtype, k)
                self.assertEqual(back[k].shape, t[k].shape, k)
                self.assertTrue(torch.equal(torch.cat([back[k]]), t[k]), k)
            # a header whose offsets run past the data is refused with the tensor's name
            with open(path, "rb") as f:
                raw = f.read()
            n = int.from_bytes(raw[:8], "little")
            header = json.loads(raw[8:8 + n])
            header["f32"]["data_offsets"][1] += 1 << 20
            text = json.dumps(header).encode()
            bad = os.path.join(d, "bad.safetensors")
            with open(bad, "wb") as f:
                f.write(len(text).to_bytes(8, "little") + text + raw[8 + n:])
            with self.assertRaisesRegex(ValueError, "'f32' data_offsets"):
                safetensors_io.load_mapped(bad)


class TokenizerTest(unittest.TestCase):
    def test_basic(self):
        self.assertEqual(basic_tokenize(" \tHeLLo!how  \n Are yoU?  "), ["hello", "!", "how", "are", "you", "?"])
        self.assertEqual(basic_tokenize("H\u00E9llo"), ["hello"])
        self.assertEqual(basic_tokenize("ah\u535A\u63A8zz"), ["ah", "\u535A", "\u63A8", "zz"])

    def test_wordpiece_reference(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "vocab.txt")
            with open(path, "w") as f:
                f.write("\n".join(["[UNK]", "[CLS]", "[SEP]", "want", "##want", "##ed", "wa", "un", "runn",
                                   "##ing", ","]) + "\n")
            tok = Tokenizer(path)
        inv = {i: w for w, i in tok.vocab.items()}
        self.assertEqual([inv[i] for i in tok.tokenize("UNwant\u00E9d,running")],
                         ["un", "##want", "##ed", ",", "runn", "##ing"])
        self.assertEqual([inv[i] for i in tok.tokenize("unwantedX running")], ["[UNK]", "runn", "##ing"])


class FeaturesTest(unittest.TestCase):
    def test_angles_are_radians(self):
        c = sized("tiny", 100)
        feat = torch.ones(c.visual_feature_dim)
        # a box centred in the right view, agent facing 0, camera 30 degrees down
        views = [[], [(torch.tensor([140.0, 140.0, 160.0, 160.0]), feat)], [], []]
        f, mask = object_features(c, views, 0.0, 30.0)
        row = c.objects_per_view[0]
        dv = c.visual_feature_dim
        self.assertEqual(mask.sum().item(), 1.0)
        self.assertAlmostEqual(f[row, dv].item(), 1.0, places=6)        # sin(90 deg)
        self.assertAlmostEqual(f[row, dv + 1].item(), 0.0, places=6)    # cos(90 deg)
        self.assertAlmostEqual(f[row, dv + 2].item(), -0.5, places=6)   # sin(-30 deg)
        self.assertAlmostEqual(f[row, dv + 3:].norm().item(), 1.0, places=5)

    def test_agent_heading_leaves_out_the_agent_yaw(self):
        c = sized("tiny", 100)
        feat = torch.ones(c.visual_feature_dim)
        views = [[(torch.tensor([200.0, 140.0, 260.0, 160.0]), feat)],
                 [(torch.tensor([140.0, 140.0, 160.0, 160.0]), feat)], [], []]
        world0, _ = object_features(c, views, 0.0, 15.0)
        world90, _ = object_features(c, views, 90.0, 15.0)
        self.assertGreater((world0 - world90).abs().max().item(), 0.5)   # the world frame turns
        c.object_heading = "agent"
        for yaw in (0.0, 90.0, 270.0):
            agent, _ = object_features(c, views, yaw, 15.0)
            self.assertTrue(torch.equal(agent, world0), yaw)              # as if facing 0
        with self.assertRaises(ValueError):
            sized("tiny", 100).__class__(object_heading="north")


def naive_decoder_step(model, prev_action, raw_mem, h_t):
    """TransformerXL as published (rel_shift, same_length mask from triu/tril), keys/values
    recomputed from the raw state memory: the oracle for the cached decoder."""
    se = model.state_encoder
    c = model.c
    x = se.word_emb(torch.tensor([prev_action]))[None]            # [qlen=1, B=1, d]
    cat = torch.cat([raw_mem, h_t[None]], 0)                       # [klen, 1, d]
    qlen, klen, mlen = 1, cat.shape[0], raw_mem.shape[0]
    all_ones = torch.ones(qlen, klen)
    mask_len = klen - c.decoder_mem_len
    mask_shift_len = qlen - mask_len if mask_len > 0 else qlen
    mask = (torch.triu(all_ones, 1 + mlen) + torch.tril(all_ones, -mask_shift_len)).bool()
    pos_emb = se.pos_emb(klen)
    for layer in se.layers:
        a = layer.dec_attn
        k, v = a.kv_net(cat).chunk(2, dim=-1)
        q = a.q_net(x)
        nh, dh = a.nh, a.dh
        qh, kh, vh = q.view(qlen, 1, nh, dh), k.view(klen, 1, nh, dh), v.view(klen, 1, nh, dh)
        r_k = a.r_net(pos_emb).view(klen, nh, dh)
        ac = torch.einsum("ibnd,jbnd->ijbn", qh + a.r_w_bias, kh)
        bd = torch.einsum("ibnd,jnd->ijbn", qh + a.r_r_bias, r_k)
        zero = torch.zeros((qlen, 1) + bd.shape[2:])
        bd = torch.cat([zero, bd], 1).view((klen + 1, qlen) + bd.shape[2:])[1:].view_as(bd)
        score = (ac + bd) * (1 / math.sqrt(dh))
        score = score.masked_fill(mask[:, :, None, None], float("-inf"))
        prob = torch.softmax(score, dim=1)
        vec = torch.einsum("ijbn,jbnd->ibnd", prob, vh).reshape(qlen, 1, nh * dh)
        x = a.layer_norm(x + a.o_net(vec))
        x = layer.pos_ff(x)
    new_mem = cat[-c.decoder_mem_len:]
    return x[0], new_mem


class DecoderCacheTest(unittest.TestCase):
    def test_cached_step_equals_published_transformer_xl(self):
        c = sized("tiny", 100)
        c.decoder_layers = 2
        m = EmBERT(c)
        random_init(m, 3)
        m.eval()
        hd = c.decoder_heads * c.decoder_head_dim
        mem_kv = [(torch.zeros(1, c.decoder_mem_len, hd), torch.zeros(1, c.decoder_mem_len, hd))
                  for _ in range(c.decoder_layers)]
        raw = torch.zeros(c.decoder_mem_len, 1, c.hidden_size)
        g = torch.Generator().manual_seed(0)
        with torch.inference_mode():
            r_ks = m.decoder_r_ks()
            for t in range(3 * c.decoder_mem_len):   # wraps the memory several times
                h_t = torch.randn(1, c.hidden_size, generator=g)
                a = t % (c.num_actions + 1)
                cached, mem_kv = m.state_encoder.step(torch.tensor([a]), h_t, mem_kv, r_ks)
                naive, raw = naive_decoder_step(m, a, raw, h_t)
                self.assertLess((cached - naive).abs().max().item(), 1e-5, f"step {t}")


class ToolsTest(unittest.TestCase):
    def test_make_random_model_script_and_converter(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "tiny")
            subprocess.run([os.path.join(ROOT, "scripts", "make-random-model"), out, "--size", "tiny",
                            "--seed", "5"], check=True, capture_output=True)
            model = load_folder(out)
            # a released-style checkpoint: wrapped, DataParallel prefix, extra training keys
            sd = {"module." + k: v for k, v in model.state_dict().items()}
            sd["module.embert.bert.embeddings.position_ids"] = torch.arange(4)
            sd["module.embert.bert.pooler.dense.weight"] = torch.zeros(2, 2)
            ckpt = os.path.join(d, "released.pt")
            torch.save({"state_dict": sd, "epoch": 3}, ckpt)
            self.assertNotIn("embert.bert.pooler.dense.weight", extract_state_dict(torch.load(ckpt)))
            conv = os.path.join(d, "converted")
            c = convert(ckpt, conv, os.path.join(out, "vocab.txt"), heads=model.c.num_attention_heads,
                        mem_len=model.c.decoder_mem_len)
            self.assertEqual(c.hidden_size, model.c.hidden_size)
            self.assertEqual(c.objects_per_view, [36, 18, 18, 18])  # not in the weights: default
            conv2 = os.path.join(d, "converted2")
            convert(ckpt, conv2, os.path.join(out, "vocab.txt"), config_path=os.path.join(out, "config.json"))
            back = load_folder(conv2)
            for k, v in model.state_dict().items():
                self.assertTrue(torch.equal(back.state_dict()[k], v), k)

    def test_session_runs_and_advances_only_to_stop(self):
        with tempfile.TemporaryDirectory() as d:
            model = make(d, "tiny", 1, next_instr_bias=50.0)   # always says "advance"
            tok = Tokenizer(os.path.join(d, "vocab.txt"), model.c.max_text_length)
        s = ReferenceSession(model, tok, "goal", ["one", "two"])
        feats, mask = object_features(model.c, [[], [], [], []], 0.0, 0.0)
        with torch.inference_mode():
            idx = [s.step(feats, mask)["instruction_index"] for _ in range(5)]
        self.assertEqual(idx, [0, 1, 2, 2, 2])   # never past the appended "stop."
        self.assertEqual(s.instructions[-1], "stop.")


if __name__ == "__main__":
    unittest.main()
