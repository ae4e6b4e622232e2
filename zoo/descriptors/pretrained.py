"""The pretrained zoo: trained models shipped inside the package, each as `zoo/weights/NAME.safetensors`
(floating-point weights in float16, no pickle) beside its model card `NAME.yaml`: what it is, the exact
command and commit that trained it, its training data and their licence, training time and machine, its
FPR95 figures, and the model config that loading builds (`zoo.models.checkpoints.MODEL_KEYS`).

`pretrained:NAME` names a shipped model wherever a checkpoint is accepted (`Descriptor.load`, `ckpts=[...]`);
`python -m zoo.pretrained` prints the cards and adds a trained run to the zoo.
"""
from __future__ import annotations

import hashlib
import os
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from omegaconf import OmegaConf
from safetensors.torch import load, save_file

from datamodules.errors import DataError
from datamodules.patches import PatchParams
from zoo.models.checkpoints import check_weights, model_config
from zoo.models.module import DescriptorModule

WEIGHTS = Path(__file__).resolve().parents[1] / "weights"
PREFIX = "pretrained:"
DEFAULT = "scene"


@dataclass(frozen=True)
class ModelCard:
    """What a shipped model is and where it comes from. `fpr95`: by evaluation set (fractions);
    `trained`: seconds, machine, date; `model`: the config loading builds."""

    name: str
    summary: str
    command: str
    commit: str
    data: str
    licence: str
    trained: dict = field(default_factory=dict)
    fpr95: dict = field(default_factory=dict)
    storage: str = "float16"
    model: dict = field(default_factory=dict)

    @property
    def patch(self) -> PatchParams:
        return PatchParams(**self.model["data"]["patch"])

    @property
    def weights(self) -> Path:
        return WEIGHTS / f"{self.name}.safetensors"


def is_pretrained(path: str | Path) -> bool:
    return str(path).startswith(PREFIX)


def cards() -> dict[str, ModelCard]:
    """Every shipped model's card, by name."""
    found = {}
    for path in sorted(WEIGHTS.glob("*.yaml")):
        try:
            found[path.stem] = ModelCard(**OmegaConf.to_container(OmegaConf.load(path), resolve=False))
        except (TypeError, ValueError) as err:
            raise DataError(f"{path}: not a model card ({err})") from None
    return found


def card(name: str | None) -> ModelCard:
    """The card of shipped model `name` (None: the default one)."""
    name = DEFAULT if name is None else str(name).removeprefix(PREFIX)
    known = cards()
    if name not in known:
        raise DataError(f"pretrained model {name!r} is not shipped; choose from {', '.join(known) or 'none'} "
                        "(python -m zoo.pretrained lists them)")
    return known[name]


def load_pretrained(name: str | None) -> tuple[DescriptorModule, str]:
    """The module of shipped model `name` (None: the default), in eval mode, and its tag `pretrained:NAME:`
    with a digest of its weights."""
    c = card(name)
    if not c.weights.is_file():
        raise DataError(f"{c.weights}: weights of pretrained model {c.name!r} missing; reinstall the package")
    module = DescriptorModule(**c.model)
    own = module.state_dict()
    data = c.weights.read_bytes()
    state = {k: v.to(own[k].dtype) if k in own else v for k, v in load(data).items()}
    check_weights(c.weights, module, state)
    module.load_state_dict(state)
    return module.eval(), f"{PREFIX}{c.name}:{hashlib.sha1(data).hexdigest()[:12]}"


def save_pretrained(ckpt: dict, card_fields: dict, fp16: bool = True) -> ModelCard:
    """Write a checkpoint's weights (floating ones in float16 where `fp16`) and its model card into the zoo;
    each file is written to a temporary name first and renamed, so a failed write leaves no half file."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", str(card_fields["name"])):
        raise DataError(f"name={card_fields['name']!r}: a shipped model's name is letters, digits, '_', '.', '-'")
    c = ModelCard(**card_fields, storage="float16" if fp16 else "float32",
                  model=model_config(ckpt["hyper_parameters"], card_fields["name"]))
    state = {k: (v.half() if fp16 and v.is_floating_point() else v).contiguous()
             for k, v in ckpt["state_dict"].items()}
    WEIGHTS.mkdir(parents=True, exist_ok=True)
    partial = c.weights.with_suffix(".partial")
    save_file(state, partial)
    os.chmod(partial, 0o644)  # readable by all, as the package's other files
    os.replace(partial, c.weights)
    card_path = WEIGHTS / f"{c.name}.yaml"
    partial = card_path.with_suffix(".partial")
    partial.write_text(OmegaConf.to_yaml(OmegaConf.create(asdict(c))))
    os.replace(partial, card_path)
    return c


def table() -> str:
    """The model cards as a Markdown table."""
    rows = []
    for c in cards().values():
        fpr = ", ".join(f"{k} {100 * v:.2f} %" for k, v in c.fpr95.items())
        minutes = c.trained.get("seconds", float("nan")) / 60
        size = c.weights.stat().st_size / 2**20 if c.weights.is_file() else float("nan")
        name = f"`{c.name}` (default)" if c.name == DEFAULT else f"`{c.name}`"
        rows.append(f"| {name} | {c.summary} | {fpr} | {minutes:.0f} min, {c.trained.get('machine', '?')} | "
                    f"{size:.1f} MB | {c.licence} |")
    return ("| name | model | FPR95 | training | weights | training data licence |\n|---|---|---|---|---|---|\n"
            + "\n".join(rows))
