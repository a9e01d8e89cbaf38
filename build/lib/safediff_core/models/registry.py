"""Every learned method by name: its config class, how its model is built, and its fixed settings.

The one place that knows which network a method name means, so that training, checkpoints, the
policy and the CLI treat all learned methods alike. What describes a method (labels, colour, its smoke
size) is its record in ``task.methods``; a new learned method adds its record there and its network
here with :func:`register_network`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from torch import nn

from safediff_core.errors import ConfigError
from safediff_core.models.baselines.haptic_act import HapticACT, HapticACTConfig
from safediff_core.models.baselines.shf import SeeHearFeelRegressor, SHFConfig
from safediff_core.models.baselines.unidoormanip import UniDoorManipConfig
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import ConditionalDiffusion, DiffusionConfig
from safediff_core.models.safediff import SafeDiffConfig


@dataclass(frozen=True)
class MethodSpec:
    """How to build one learned method."""

    config_class: type[PlanIOConfig]
    fixed: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Config fields the method name pins (``safediff_v`` = SafeDiff with ``tactile=False``)."""
    regressor: type[nn.Module] | None = None
    """The direct regressor's class; ``None`` = a diffusion method (a denoiser sampled with DDIM,
    its network built by ``config.build_net()``)."""

    @property
    def diffusion(self) -> bool:
        return self.regressor is None


METHOD_SPECS: dict[str, MethodSpec] = {
    "safediff": MethodSpec(SafeDiffConfig, fixed={"tactile": True}),
    "safediff_v": MethodSpec(SafeDiffConfig, fixed={"tactile": False}),
    "unidoormanip": MethodSpec(UniDoorManipConfig),
    "shf": MethodSpec(SHFConfig, regressor=SeeHearFeelRegressor),
    "haptic_act": MethodSpec(HapticACTConfig, regressor=HapticACT),
}
"""The network of every learned method of ``task.methods.METHODS``, by its name."""


def register_network(name: str, spec: MethodSpec) -> MethodSpec:
    """Register the network of the learned method ``name`` (refused if one is registered)."""
    if name in METHOD_SPECS:
        raise ConfigError(f"learned method {name!r} already has a network")
    METHOD_SPECS[name] = spec
    return spec


def method_spec(method: str) -> MethodSpec:
    if method not in METHOD_SPECS:
        raise ConfigError(f"unknown learned method {method!r}: choose one of {', '.join(METHOD_SPECS)}")
    return METHOD_SPECS[method]


def default_config(method: str, base: PlanIOConfig | None = None) -> PlanIOConfig:
    """The method's config: ``base`` (or the class defaults) with the method's pinned fields applied.

    A ``base`` of another config class is refused: a SafeDiff config cannot describe an ACT model.
    """
    spec = method_spec(method)
    if base is None:
        base = spec.config_class()
    elif type(base) is not spec.config_class:
        raise ConfigError(f"method {method!r} takes a {spec.config_class.__name__}, got a {type(base).__name__}")
    return dataclasses.replace(base, **spec.fixed)


def build_model(
    method: str, config: PlanIOConfig | None = None, diffusion_config: DiffusionConfig | None = None
) -> nn.Module:
    """A fresh model of ``method``; every model has ``compute_loss(batch)``, ``sample(image, state,
    force)``, ``model_config`` and ``stochastic`` (whether ``sample`` starts from noise)."""
    spec = method_spec(method)
    config = default_config(method, config)
    if spec.diffusion:
        return ConditionalDiffusion(config, diffusion_config)
    if diffusion_config is not None:
        raise ConfigError(f"method {method!r} is a regressor and takes no diffusion config")
    return spec.regressor(config)
