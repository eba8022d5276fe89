"""Typed YAML: a `configs/` file read into a dataclass, checked strictly, with `--set`
overrides. Every room's config (run, executor, safety, transport, train) loads through it."""

from stack.config.typed import (
    apply_overrides,
    available,
    configs_dir,
    from_dict,
    load,
    load_yaml,
    named_config,
    parse_override,
    to_dict,
)

__all__ = [
    "apply_overrides",
    "available",
    "configs_dir",
    "from_dict",
    "load",
    "load_yaml",
    "named_config",
    "parse_override",
    "to_dict",
]
