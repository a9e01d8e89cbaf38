"""Checkpoints: weights as safetensors, config and normaliser as JSON. Loading never unpickles code.

A checkpoint is a folder: ``model.safetensors``, ``config.json`` (format version, method, model
config and, for the diffusion methods, the diffusion config), ``normalizer.json`` and ``SHA256SUMS``
(the SHA-256 of each of the three, in ``sha256sum`` format, so ``sha256sum -c SHA256SUMS`` checks a
copy by hand). Loading checks every file against ``SHA256SUMS`` first, so a changed number in the
normaliser or the config is refused naming the file instead of planning with it; then the format and
the method, rebuilds the model from the stored config and loads the weights strictly, so a checkpoint
of another method or architecture is refused with a message instead of half-loading.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from torch import nn

from safediff_core.errors import ConfigError, SafeDiffError
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.normalizer import Normalizer
from safediff_core.models.weight_encoding import check_encoding, decode_state, encode_state
from safediff_core.utils.atomic import atomic_path, read_json_object, write_json_atomic

CHECKPOINT_FORMAT = 3
"""2: ``config.json`` records the SHA-256 of ``model.safetensors`` (``weights_sha256``), checked on load.
3: ``SHA256SUMS`` covers every file a checkpoint loads (weights, config, normaliser)."""
CHECKSUM_FILE = "SHA256SUMS"
COVERED_FILES = ("config.json", "model.safetensors", "normalizer.json")
"""The files a checkpoint loads, each listed in :data:`CHECKSUM_FILE`."""


class CheckpointError(SafeDiffError):
    """A checkpoint folder that cannot be used for what was asked; the message says why."""


def resolve_checkpoint_dir(path: Path) -> Path:
    """A checkpoint folder, given either itself or a training run directory (whose ``best/`` is used)."""
    path = Path(path)
    return path / "best" if (path / "best" / "config.json").exists() else path


def save_checkpoint(
    run_dir: Path,
    model: nn.Module,
    method: str,
    normalizer: Normalizer,
    extra: dict | None = None,
    encoding: str = "float32",
) -> Path:
    """Write ``model`` (its current weights, stored in ``encoding``: ``models.weight_encoding``) into
    ``run_dir``; each file is replaced atomically."""
    from safetensors.torch import save_file

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    stored = encode_state(model.state_dict(), encoding)
    with atomic_path(run_dir / "model.safetensors") as tmp:
        save_file(stored, str(tmp))
        digest = _sha256(tmp)
    config = {
        "format": CHECKPOINT_FORMAT,
        "method": method,
        "weights_sha256": digest,
        "weight_encoding": encoding,
        "model_config": dataclasses.asdict(model.model_config),
        **({"diffusion_config": dataclasses.asdict(model.diffusion_config)} if model.stochastic else {}),
        **(extra or {}),
    }
    write_json_atomic(run_dir / "config.json", config)
    write_json_atomic(run_dir / "normalizer.json", dataclasses.asdict(normalizer))
    write_checksums(run_dir)
    return run_dir


def write_checksums(run_dir: Path) -> Path:
    """Write ``SHA256SUMS`` for the checkpoint files in ``run_dir`` (atomically, last, so a folder
    whose files were interrupted mid-write fails its check)."""
    lines = "".join(f"{_sha256(Path(run_dir) / name)}  {name}\n" for name in COVERED_FILES)
    path = Path(run_dir) / CHECKSUM_FILE
    with atomic_path(path) as tmp:
        Path(tmp).write_text(lines)
    return path


def verify_checksums(run_dir: Path) -> None:
    """Refuse a checkpoint whose files do not match its ``SHA256SUMS``, naming the file."""
    path = Path(run_dir) / CHECKSUM_FILE
    if not path.exists():
        raise CheckpointError(f"{path} is missing: the checkpoint folder is incomplete or older than format 3")
    recorded: dict[str, str] = {}
    for line in path.read_text(errors="replace").splitlines():
        digest, _, name = line.partition("  ")
        recorded[name] = digest
    for name in COVERED_FILES:
        file = Path(run_dir) / name
        if not file.exists():
            raise CheckpointError(f"{file} is missing: the checkpoint folder is incomplete")
        if recorded.get(name) != _sha256(file):
            raise CheckpointError(
                f"{file}: its SHA-256 is not the one {CHECKSUM_FILE} records: the file is corrupt or was changed"
            )


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _read_json(path: Path) -> dict:
    """A checkpoint's JSON file as a dict, or a :class:`CheckpointError` naming the file."""
    return read_json_object(path, CheckpointError, "the checkpoint is incomplete or corrupt")


def _field_names(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _build_config(cls, data: dict, where: Path):
    fields = _field_names(cls)
    unknown = set(data) - fields
    if unknown:
        from safediff_core.models.registry import METHOD_SPECS

        owners = sorted(
            {s.config_class.__name__ for s in METHOD_SPECS.values() if set(data) <= _field_names(s.config_class)}
        )
        if owners:
            raise CheckpointError(
                f"{where}: its config.json names a method whose {cls.__name__} has no field(s) {sorted(unknown)}; "
                f"the stored model config is a {' or '.join(owners)}: config.json's method was changed or mixed up"
            )
        raise CheckpointError(
            f"{where}: {cls.__name__} has no field(s) {sorted(unknown)}: the stored config was written by "
            "another safediff version"
        )
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    return cls(**values)


def load_checkpoint(
    run_dir: Path, expected_method: str | None = None, expected_config: PlanIOConfig | None = None
) -> tuple[nn.Module, Normalizer, dict]:
    """Load a checkpoint folder (or a run directory's ``best/``); returns (model in eval mode,
    normaliser, the stored config dict)."""
    from safetensors.torch import load_file

    from safediff_core.models.registry import METHOD_SPECS, build_model, default_config

    run_dir = resolve_checkpoint_dir(run_dir)
    config_path = run_dir / "config.json"
    if not config_path.exists():
        raise CheckpointError(f"{run_dir} is not a safediff checkpoint (no config.json)")
    meta = _read_json(config_path)
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(
            f"{run_dir}: checkpoint format {meta.get('format')}, this safediff reads {CHECKPOINT_FORMAT}: "
            "train it again (or re-save it with models.checkpoint.save_checkpoint)"
        )
    verify_checksums(run_dir)
    if expected_method is not None and meta.get("method") != expected_method:
        raise CheckpointError(f"{run_dir} holds a {meta.get('method')!r} model, not {expected_method!r}")
    method = meta.get("method")
    if method not in METHOD_SPECS:
        raise CheckpointError(f"{run_dir} holds a model of unknown method {method!r}")
    model_config = _build_config(METHOD_SPECS[method].config_class, meta["model_config"], run_dir)
    if default_config(method, model_config) != model_config:
        raise CheckpointError(
            f"{run_dir}: its model config contradicts method {method!r}, which requires {METHOD_SPECS[method].fixed}"
        )
    if expected_config is not None and model_config != expected_config:
        raise CheckpointError(f"{run_dir} was trained with {model_config}, expected {expected_config}")
    diffusion = meta.get("diffusion_config")
    if diffusion is not None:
        # Written before the parameterisation was a setting: those models predict the noise.
        diffusion = {"prediction_type": "epsilon", **diffusion}
    model = build_model(method, model_config, _build_config(DiffusionConfig, diffusion, run_dir) if diffusion else None)
    weights = run_dir / "model.safetensors"
    if not weights.exists():
        raise CheckpointError(f"{weights} is missing: the checkpoint folder is incomplete")
    if _sha256(weights) != meta.get("weights_sha256"):
        raise CheckpointError(
            f"{weights}: its SHA-256 is not the one config.json records: the file is corrupt or was replaced"
        )
    try:
        encoding = check_encoding(meta.get("weight_encoding", "float32"))  # float32 before it was recorded
    except ConfigError as err:
        raise CheckpointError(f"{run_dir}: {err}") from err
    try:
        state = decode_state(load_file(str(weights)), encoding)
    except Exception as err:  # noqa: BLE001 - safetensors raises its own error type for a bad file
        raise CheckpointError(f"{weights} cannot be read ({type(err).__name__}: {err})") from err
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise CheckpointError(f"{run_dir}: weights do not match the stored config: {err}") from err
    model.eval()
    try:
        normalizer = Normalizer.load(run_dir / "normalizer.json")
    except ConfigError as err:
        raise CheckpointError(f"checkpoint {run_dir}: {err}") from err
    states, labels = len(normalizer.state_min), len(normalizer.label_min)
    if states != model_config.robot_state_dim or labels not in (7, model_config.horizon):
        raise CheckpointError(
            f"{run_dir / 'normalizer.json'} holds {states} state ranges and {labels} label ranges; the model "
            f"reads a {model_config.robot_state_dim}-D state and plans {model_config.horizon} states"
        )
    return model, normalizer, meta
