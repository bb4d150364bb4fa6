"""The config a dataset's trials ran with: read from each bag, kept per source in
``dataset.json``, and given back to whatever reads the dataset (evaluation, noise floor,
procedure plots), never today's defaults.

Sources may be pooled only where their configs agree on what shapes a trial: the simulated
robot, world and sensors (``sim``), and the controller preset and wheel loops the trial ran
with. Trial sampling ranges (``trials``) and the other preset may differ.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Iterable, Optional, Tuple

from dataset.errors import DatasetError
from nodes.common.config import config_hash
from nodes.common.errors import ConfigError
from nodes.sim.settings import AgvConfig, config_as_yaml_mapping, config_from_mapping

# legacy rides ran on the robot, with the legacy script: the legacy preset of the defaults
LEGACY_NOTE = "assumed: the legacy preset of the defaults (the ride logs record no config)"


def legacy_config() -> Tuple[str, Dict[str, Any]]:
    """(hash, mapping) recorded for imported legacy rides."""
    config = AgvConfig()
    return config_hash(config), config_as_yaml_mapping(config)


def shaping_part(config: Dict[str, Any], controller: str) -> Dict[str, Any]:
    """What of a whole config shapes a trial run with preset ``controller``."""
    wheels = "legacy_wheels" if controller == "legacy" else "wheels"
    return {
        "controller": controller,
        "sim": config.get("sim"),
        wheels: config.get(wheels),
        f"controllers.{controller}": (config.get("controllers") or {}).get(controller),
    }


def first_difference(a: Any, b: Any, where: str = "") -> Optional[str]:
    """``field: a != b`` for the first dotted field where two mappings differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            inner = first_difference(a.get(key), b.get(key), f"{where}.{key}" if where else key)
            if inner is not None:
                return inner
        return None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return None
    return None if a == b else f"{where or 'config'}: {a!r} != {b!r}"


def pool(entries: Iterable[Tuple[str, str, Dict[str, Any], str]]) -> Dict[str, Dict[str, Any]]:
    """``{hash: config}`` of sources given as (path, hash, config, controller); raises
    :class:`DatasetError` naming two sources and the field where they differ in a way that
    matters."""
    configs: Dict[str, Dict[str, Any]] = {}
    first: Optional[Tuple[str, Dict[str, Any]]] = None
    compared = set()  # (hash, preset) pairs already checked: one comparison each
    for path, digest, config, controller in entries:
        if (digest, controller) in compared:
            continue
        compared.add((digest, controller))
        part = shaping_part(config, controller)
        if first is None:
            first = (path, part)
        else:
            diff = first_difference(first[1], part)
            if diff is not None:
                raise DatasetError(
                    f"{path} and {first[0]} ran with different configs ({diff}); "
                    "build one dataset per config"
                )
        configs.setdefault(digest, config)
    return configs


def dataset_config(manifest: Dict[str, Any], where: str) -> AgvConfig:
    """The config a dataset's trials ran with (``where`` names the dataset in errors)."""
    configs: Dict[str, Any] = manifest.get("configs") or {}
    if not configs:
        raise DatasetError(
            f"{where}: dataset.json records no config (built by an older version); rebuild it"
        )
    # pooled configs agree on everything that shapes a trial: any one serves
    return config_of(next(iter(configs.values())), f"{where} (dataset.json)")


def config_of(mapping: Dict[str, Any], where: str) -> AgvConfig:
    """A recorded config mapping as the config object (``where`` names it in errors)."""
    try:
        return config_from_mapping(mapping, where)
    except ConfigError as err:
        raise DatasetError(str(err)) from err
