"""Name -> class registries (as timm's `register_model`): checkpoints and configs name their backbone,
head or handcrafted method, never an import path, so loading a checkpoint cannot reach other code.

    @BACKBONES.register("densenet")
    class DenseNet(Backbone): ...

A registry imports its package on first use, and each package imports all its modules, so adding a
backbone, head or handcrafted method is one file (plus one yaml in `conf/`).
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable
from typing import Any

from datamodules.errors import DataError


class Registry:
    """Entries of one kind (`backbone`, `head`, `handcrafted`) by name, each with optional metadata."""

    def __init__(self, kind: str, package: str):
        self.kind, self.package = kind, package
        self._entries: dict[str, Any] = {}
        self._info: dict[str, dict] = {}

    def register(self, name: str, **info) -> Callable[[Any], Any]:
        """Decorator adding a class or function under `name`, with metadata `info` (`receives`: the names
        of what its builder knows, e.g. a backbone's patch `scales`, that it takes as arguments)."""

        def add(entry: Any) -> Any:
            if name in self._entries and self._entries[name] is not entry:
                raise ValueError(f"{self.kind} {name!r} registered twice")
            self._entries[name], self._info[name] = entry, info
            return entry

        return add

    def _load(self) -> None:
        importlib.import_module(self.package)

    def names(self) -> list[str]:
        self._load()
        return sorted(self._entries)

    def get(self, name: str, key: str | None = None) -> Any:
        """The entry called `name`; an unknown name is a `DataError` naming `key` and the choices."""
        self._load()
        if name not in self._entries:
            raise DataError(f"{key or self.kind}: unknown {self.kind} {name!r}; choose from {', '.join(self.names())}")
        return self._entries[name]

    def build(self, config: dict, key: str, optional: dict | None = None, **kwargs) -> Any:
        """The entry named by `config["name"]`, called with the config's other keys, `kwargs`, and those
        of `optional` that it was registered to receive (`register(name, receives=(...))`); a config
        without a name or with arguments the entry does not take is a `DataError` naming `key`."""
        if not isinstance(config, dict) or not isinstance(config.get("name"), str):
            raise DataError(f"{key}: expected a mapping with a `name` (one of {', '.join(self.names())})")
        entry = self.get(config["name"], key)
        params = {k: v for k, v in config.items() if k != "name"}
        signature = inspect.signature(entry)
        receives = self._info[config["name"]].get("receives", ())
        kwargs = {k: v for k, v in (optional or {}).items() if k in receives} | kwargs
        clash = sorted(set(params) & set(kwargs))
        if clash:
            raise DataError(f"{key}.{clash[0]}: set by the model (from the data or the backbone); remove it")
        try:
            signature.bind(**params, **kwargs)
        except TypeError as err:
            raise DataError(f"{key} {config['name']!r}: {err}; see conf/{self.kind}/{config['name']}.yaml") from None
        return entry(**params, **kwargs)

    def build_copies(self, config: dict | None, key: str, copies: int, container: str, default: str,
                     **kwargs) -> list[Any]:
        """`copies` entries from one nested config (`{"name": default}` where None) inside the entry
        `container`, e.g. the towers of `backbone=towers`; a nested `container` is refused."""
        config = {"name": default} if config is None else config
        if isinstance(config, dict) and config.get("name") == container:
            raise DataError(f"{key}.name={container}: {key} is one {self.kind} inside {container}; name another "
                            f"one, e.g. {default}")
        return [self.build(config, key, **kwargs) for _ in range(copies)]

    def info(self, name: str) -> dict:
        self.get(name)
        return self._info[name]

    def name_of(self, entry: Any) -> str | None:
        """The registered name of `entry`, or None."""
        self._load()
        return next((name for name, known in self._entries.items() if known is entry), None)


def import_submodules(package: str, path: list[str]) -> None:
    """Import every module of a package (its `__init__` calls this), so each registers itself."""
    for module in pkgutil.iter_modules(path):
        importlib.import_module(f"{package}.{module.name}")


BACKBONES = Registry("backbone", "zoo.models.backbones")
HEADS = Registry("head", "zoo.models.heads")
HANDCRAFTED = Registry("handcrafted", "zoo.handcrafted")
