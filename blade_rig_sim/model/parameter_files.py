"""ROS 2 parameter files, read safely.

A bounded YAML loader and the ``/**`` and node sections flattened with dots
(``structure.radius_m``), as ROS 2 does; what the values mean is :mod:`blade_rig_sim.model.params`'s
to check.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import yaml

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.files import read_text

__all__ = ["MAX_YAML_ALIASES", "flatten", "read_parameter_file", "read_yaml"]


def flatten(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """Flatten nested mappings with dotted keys, as ROS 2 parameter files do.

    Parameters
    ----------
    tree : mapping
        The nested mappings.
    prefix : str, optional
        The keys' prefix (the parent's dotted key).
    """
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


#: Aliases one YAML document may use: enough for any hand-written file, too few for an alias
#: bomb, whose expansion (by flattening or printing) would be exponential in them.
MAX_YAML_ALIASES = 16


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing documents with more than ``MAX_YAML_ALIASES`` aliases."""

    aliases = 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_YAML_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_YAML_ALIASES} aliases")
        node: yaml.Node | None = super().compose_node(parent, index)
        return node


def read_yaml(path: str | Path, what: str = "config") -> object:
    """A YAML file's document.

    A missing, unreadable, oversized, non-UTF-8, malformed or alias-bombed file (or one that is not
    a regular file) is one ConfigError.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    what : str, optional
        What it is, for the error message.
    """
    path = Path(path)
    try:
        text = read_text(path, what)
    except InputError as exc:
        raise ConfigError(what, str(exc).removeprefix(f"{what}: ")) from None
    loader = _BoundedLoader(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise ConfigError(what, f"{path} is not valid YAML: {exc}") from None
    finally:
        loader.dispose()


def read_parameter_file(path: str | Path, node_name: str = "rig_node") -> dict[str, object]:
    """Read a ROS 2 parameters YAML file: the ``/**`` section, then ``node_name``'s, flattened.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    node_name : str, optional
        The node whose section is read after ``/**``'s.
    """
    path = Path(path)
    doc = read_yaml(path)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError("config", f"{path}: expected a mapping of node names")
    flat: dict[str, object] = {}
    for section in ("/**", node_name, f"/{node_name}"):
        body = doc.get(section)
        if body is None:
            continue
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ConfigError("config", f"{path}: section '{section}' has no ros__parameters")
        flat.update(flatten(body["ros__parameters"]))
    if not flat and doc:
        raise ConfigError("config", f"{path}: no '/**' or '{node_name}' section")
    return flat
