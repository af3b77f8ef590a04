"""Name -> policy factory.  Each entry names a module and a factory
``make_policy(task, env, **kwargs) -> Policy`` in it; modules are imported on first use, so that
building a guidance law does not import torch.  Adding a policy is one line here plus its
module in ``controllers/``; ``eval/`` needs no change.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["POLICY_SPECS", "PolicyUnavailable", "make_policy"]

# name: (module, factory keyword arguments)
POLICY_SPECS: dict[str, tuple[str, dict[str, Any]]] = {
    "zero": ("controllers.zero_order", {}),
    "first": ("controllers.first_order", {}),
    "exact": ("controllers.exact", {}),
    "ppo": ("controllers.ppo", {"variant": "ppo"}),
    "residual_ppo": ("controllers.ppo", {"variant": "residual"}),
}


class PolicyUnavailable(RuntimeError):
    """The policy has no artifact for this task (e.g. no trained model file)."""


def make_policy(name: str, task: str, env: Any, **kwargs: Any) -> Any:
    """Instantiate policy ``name`` for ``task`` from ``env``'s nominal model.

    Raises
    ------
    ValueError
        Unknown name.
    PolicyUnavailable
        The policy has no artifact for this task.  (A module that fails to import raises its
        own error: a broken policy must fail loudly, not be reported as missing.)
    """
    if name not in POLICY_SPECS:
        raise ValueError(f"unknown policy {name!r}; allowed: {', '.join(POLICY_SPECS)}")
    module_name, defaults = POLICY_SPECS[name]
    factory = importlib.import_module(module_name).make_policy
    return factory(task, env, **{**defaults, **kwargs})
