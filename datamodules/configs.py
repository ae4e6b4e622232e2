"""Where the project's configs are: `zoo/conf` in an installed wheel (the top-level `conf/` travels
inside it as package data, beside this package), else the source tree's `conf/`."""
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = _ROOT / "zoo" / "conf" if (_ROOT / "zoo" / "conf").is_dir() else _ROOT / "conf"
