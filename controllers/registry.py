"""Name -> policy factory, resolved lazily so a policy whose module has not landed (or fails to
import) is reported as missing instead of breaking everything else.

Each entry names a module and a factory ``make_policy(task, env, **kwargs) -> Policy`` in it.
Adding a policy is one line here plus its module in ``controllers/``; ``eval/`` needs no change.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["POLICY_SPECS", "PolicyUnavailable", "make_policy", "available_policies"]

# name: (module, factory keyword arguments)
POLICY_SPECS: dict[str, tuple[str, dict[str, Any]]] = {
    "zero": ("controllers.zero_order", {}),
    "first": ("controllers.first_order", {}),
    "exact": ("controllers.exact", {}),
    "ppo": ("controllers.ppo", {"variant": "ppo"}),
    "residual_ppo": ("controllers.ppo", {"variant": "residual"}),
}


class PolicyUnavailable(RuntimeError):
    """The policy's module or its pretrained artifact is not available."""


def make_policy(name: str, task: str, env: Any, **kwargs: Any) -> Any:
    """Instantiate policy ``name`` for ``task`` from ``env``'s nominal model.

    Raises
    ------
    ValueError
        Unknown name.
    PolicyUnavailable
        Its module is missing or cannot be imported, or it has no artifact for this task.
    """
    if name not in POLICY_SPECS:
        raise ValueError(f"unknown policy {name!r}; allowed: {', '.join(POLICY_SPECS)}")
    module_name, defaults = POLICY_SPECS[name]
    try:
        module = importlib.import_module(module_name)
        factory = module.make_policy
    except (ImportError, AttributeError) as exc:
        raise PolicyUnavailable(f"policy {name!r} unavailable: {exc}") from exc
    return factory(task, env, **{**defaults, **kwargs})


def available_policies() -> list[str]:
    """Names whose module imports (artifacts are checked only when instantiated)."""
    names = []
    for name, (module_name, _) in POLICY_SPECS.items():
        try:
            importlib.import_module(module_name)
        except ImportError:
            continue
        names.append(name)
    return names
