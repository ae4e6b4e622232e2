"""Parameter dataclasses from config nodes: every value converted to its field's type, or one error
naming its key."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

from datamodules.errors import DataError

T = TypeVar("T")


def config_params(cls: type[T], node: Mapping, key: str) -> T:
    """The dataclass `cls` of config node `key`: interpolations resolved, each value converted to its
    field's type (an OmegaConf structured config; lists of tuple fields become tuples, a single value a
    tuple of one), then `cls`'s own checks. `node` may also be a plain dict (a config converted by
    Hydra's instantiate).
    A value that does not convert or resolve, an unknown key or a node that is not a mapping stops with
    a `DataError` naming the key."""
    own = fields(cls)
    names = ", ".join(f.name for f in own)
    schema = OmegaConf.structured(cls)
    if isinstance(node, DictConfig):
        try:
            values = OmegaConf.to_container(node, resolve=True)
        except OmegaConfBaseException as err:
            raise DataError(f"{err.full_key or key}: {str(err.msg).splitlines()[0]}") from None
    elif isinstance(node, Mapping):
        values = dict(node)  # converted by Hydra's instantiate: resolved already
    else:
        raise DataError(f"{key}: expected a mapping of {names}")
    tuples = {f.name for f in own if str(f.type).startswith("tuple")}
    values = {k: [v] if k in tuples and isinstance(v, (int, float, str)) else v for k, v in values.items()}
    try:
        values = OmegaConf.to_container(OmegaConf.merge(schema, values))
    except ConfigKeyError as err:
        raise DataError(f"{key}.{err.key}: unknown key; choose from {names}") from None
    except OmegaConfBaseException as err:
        raise DataError(f"{key}.{err.full_key}: {str(err.msg).splitlines()[0]}" if err.full_key
                        else f"{key}: {str(err.msg).splitlines()[0]}") from None
    return cls(**{k: tuple(v) if k in tuples else v for k, v in values.items()})


def number_tuple(value) -> tuple[float, ...]:
    """A list of numbers as a tuple of floats; () for anything else (a string, not its characters)."""
    if isinstance(value, str):
        return ()
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        return ()


def check_choices(values, choices, key: str) -> None:
    """Every entry of `values` must be one of `choices` (config key `key`)."""
    unknown = [v for v in values if v not in choices]
    if unknown:
        raise DataError(f"{key}: unknown {unknown}; choose from {', '.join(choices)}")
