"""Model configuration, mirroring model/include/embert/model/config.h and config.json keys."""
import dataclasses
import json
from typing import Dict, List

ALFRED_ACTIONS = ["MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "PickupObject",
                  "PutObject", "OpenObject", "CloseObject", "ToggleObjectOn", "ToggleObjectOff",
                  "SliceObject", "Stop"]


@dataclasses.dataclass
class ModelConfig:
    vocab_size: int = 30522
    hidden_size: int = 768
    num_hidden_layers: int = 12
    num_attention_heads: int = 12
    intermediate_size: int = 3072
    max_position_embeddings: int = 512
    type_vocab_size: int = 2
    layer_norm_eps: float = 1e-12
    visual_feature_dim: int = 2048
    img_projection_dim: int = 1024
    objects_per_view: List[int] = dataclasses.field(default_factory=lambda: [36, 18, 18, 18])
    image_width: int = 300
    image_height: int = 300
    # frame of the heading feature (model/include/embert/model/config.h ObjectHeading): "world"
    # adds the agent's yaw (DESIGN §3, as released), "agent" leaves it out
    object_heading: str = "world"
    decoder_layers: int = 2
    decoder_heads: int = 8
    decoder_head_dim: int = 64
    decoder_inner_size: int = 512
    decoder_mem_len: int = 200
    action_embedding_dim: int = 100
    decoder_layer_norm_eps: float = 1e-5
    # mask the decoder memory's empty slots (the zero states before an episode's first mem_len
    # steps) instead of attending to them, as released (DESIGN §3 keeps them unmasked)
    decoder_mask_empty_memory: bool = False
    actions: List[str] = dataclasses.field(default_factory=lambda: list(ALFRED_ACTIONS))
    num_object_classes: int = 0
    has_receptacle_scorer: bool = True
    # the action logits also read the object scorer's choice: actor(dec) + target_actor(the
    # detections' final rows pooled by softmax(object logits)); False as released (DESIGN §3)
    actor_reads_target: bool = False
    # object tags (as OSCAR's): each detection's embedding also gets tag_embedding(softmax(
    # tag_classifier(features))), a class distribution over object_tags classes from a fixed
    # classifier fitted to the training detections, mapped to the hidden size; 0 = none (DESIGN §3)
    object_tags: int = 0
    # the tag classes' names, in tag order ("" for the unnamed class 0), and per interaction action
    # the classes it targeted in the training data; empty when unknown. embertd's object
    # grounding reads them (docs/api.md, "Object grounding")
    object_tag_classes: List[str] = dataclasses.field(default_factory=list)
    object_tag_targets: Dict[str, List[str]] = dataclasses.field(default_factory=dict)
    next_instruction_threshold: float = 0.75
    max_text_length: int = 128

    def __post_init__(self):
        if self.object_heading not in ("world", "agent"):
            raise ValueError(f"object_heading is {self.object_heading!r}, must be 'world' or 'agent'")

    def heading_base_deg(self, agent_yaw_deg):
        """The yaw that an object's heading is measured from (object_heading)."""
        return agent_yaw_deg if self.object_heading == "world" else 0.0

    @property
    def num_actions(self):
        return len(self.actions)

    @property
    def total_objects(self):
        return sum(self.objects_per_view)

    @property
    def object_feature_dim(self):
        return self.visual_feature_dim + 8

    def to_json(self):
        d = dataclasses.asdict(self)
        d["model_type"] = "embert"
        return json.dumps(d, indent=2) + "\n"

    @staticmethod
    def from_json(text):
        d = json.loads(text)
        d.pop("model_type", None)
        d.pop("note", None)
        return ModelConfig(**d)


def sized(size, vocab_size):
    """Configs for scripts/make-random-model --size."""
    if size == "full":
        return ModelConfig(vocab_size=max(vocab_size, 30522))
    if size == "small":
        return ModelConfig(vocab_size=vocab_size, hidden_size=64, num_hidden_layers=2,
                           num_attention_heads=4, intermediate_size=128,
                           max_position_embeddings=128, visual_feature_dim=32,
                           img_projection_dim=48, objects_per_view=[8, 4, 4, 4], decoder_layers=2,
                           decoder_heads=4, decoder_head_dim=16, decoder_inner_size=64,
                           decoder_mem_len=8, action_embedding_dim=16, max_text_length=96)
    if size == "tiny":
        return ModelConfig(vocab_size=vocab_size, hidden_size=32, num_hidden_layers=2,
                           num_attention_heads=2, intermediate_size=64,
                           max_position_embeddings=128, visual_feature_dim=16,
                           img_projection_dim=24, objects_per_view=[4, 2, 2, 2], decoder_layers=1,
                           decoder_heads=2, decoder_head_dim=8, decoder_inner_size=32,
                           decoder_mem_len=4, action_embedding_dim=8, max_text_length=96)
    raise ValueError(f"unknown size {size!r}: tiny, small or full")
