"""Config helpers: plain containers for hyperparameters, and instantiation limited to our code.

A checkpoint's hyperparameters name the networks and optimisers by ``_target_``; instantiating
an arbitrary dotted path from a file would run whatever it names, and Hydra instantiates nested
targets too, so every ``_target_`` in the tree must be one of the exact classes listed here.
"""

from __future__ import annotations

from typing import Any

# Everything a model config may instantiate, by exact dotted path: the networks and the optimisers.
# A prefix rule ("surrogates.") would admit any function of ours, file writers included.
ALLOWED_TARGETS = frozenset(
    {
        "surrogates.networks.patchgan.PatchGANGenerator",
        "surrogates.networks.patchgan.PatchDiscriminator3D",
        "surrogates.networks.grown.GrownPatchGANGenerator",
        "surrogates.networks.grown.GrownGan2D3DGenerator",
        "surrogates.networks.gan2d3d.Gan2D3DGenerator",
        "surrogates.networks.gan2d3d.Gan2D3DDiscriminator",
        "surrogates.networks.slice2d.SliceGenerator",
        "surrogates.networks.slice2d.SliceDiscriminator",
        "torch.optim.Adam",
        "torch.optim.AdamW",
        "torch.optim.SGD",
        "torch.optim.RMSprop",
    }
)


class UnsafeConfigError(ValueError):
    """A config (typically a checkpoint's hyperparameters) names code outside the allowlist."""


def check_tree(cfg: Any, where: str = "") -> None:
    """Refuse a config tree that would run anything but our networks and optimisers.

    Walks every dict and list at any depth: each ``_target_`` must be in :data:`ALLOWED_TARGETS`,
    and no string may hold an OmegaConf interpolation (``${oc.decode:...}`` builds new nodes,
    targets included, only when resolved), so what is checked is what gets instantiated.
    """
    if isinstance(cfg, dict):
        for k, v in cfg.items():
            key = f"{where}.{k}" if where else str(k)
            if k == "_target_" and v not in ALLOWED_TARGETS:
                raise UnsafeConfigError(
                    f"{key}: {v!r} is not one of the allowed classes ({', '.join(sorted(ALLOWED_TARGETS))})"
                )
            check_tree(v, key)
    elif isinstance(cfg, (list, tuple)):
        for i, v in enumerate(cfg):
            check_tree(v, f"{where}[{i}]")
    elif isinstance(cfg, str) and "${" in cfg:
        raise UnsafeConfigError(
            f"{where}: interpolation {cfg!r} not allowed in a stored config (values must be resolved)"
        )


def plain(cfg: Any) -> Any:
    """OmegaConf containers -> dicts and lists (safe to store in a weights_only checkpoint)."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(cfg, (DictConfig, ListConfig)):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    if isinstance(cfg, dict):
        return {k: plain(v) for k, v in cfg.items()}
    if isinstance(cfg, (list, tuple)):
        return [plain(v) for v in cfg]
    return cfg


def instantiate_safe(cfg: dict, partial: bool = False, **kwargs):
    """``hydra.utils.instantiate`` for a config whose every ``_target_``, at any depth, is one of
    :data:`ALLOWED_TARGETS` (see :func:`check_tree`)."""
    from hydra.utils import instantiate

    cfg = plain(cfg)
    if not isinstance(cfg, dict) or "_target_" not in cfg:
        raise UnsafeConfigError(f"_target_: expected a config naming one of {sorted(ALLOWED_TARGETS)}, got {cfg!r}")
    check_tree(cfg)
    cfg = dict(cfg)
    if partial:
        cfg["_partial_"] = True
    return instantiate(cfg, **kwargs)


_CLAIMED: dict[tuple[str, str], str] = {}


def run_id(parent: str | None = None) -> str:
    """A run folder name no other run shares: ``<start time>_<host>-<pid>``, even for runs started
    in the same second on one node or many.

    Under SLURM ``slurm-<job>[_<array task>]``, which a requeued job keeps, so it resumes in its
    own folder with ``ckpt_path=last``. Several trainings inside one job (seeds one after
    another, or ``srun -n2``) must not share it: a task other than 0 adds ``-task<SLURM_PROCID>``,
    and with ``parent`` (the folder the run folders live in) the k-th run that the job starts
    within one attempt gets ``-<k>`` from k = 1 on, claimed by exclusive file creation under
    ``parent/.claims``; the count starts again for each attempt (SLURM_RESTART_COUNT), so a
    requeued job's runs find their own folders in the order its script starts them."""
    import datetime
    import os
    import socket

    env = os.environ
    if not env.get("SLURM_JOB_ID") or env.get("WAKEPLAN_IGNORE_SLURM"):
        return f"{datetime.datetime.now():%Y-%m-%d_%H-%M-%S}_{socket.gethostname().split('.')[0]}-{os.getpid()}"
    if env.get("SLURM_ARRAY_JOB_ID") and env.get("SLURM_ARRAY_TASK_ID"):
        base = f"slurm-{env['SLURM_ARRAY_JOB_ID']}_{env['SLURM_ARRAY_TASK_ID']}"
    else:
        base = f"slurm-{env['SLURM_JOB_ID']}"
    if env.get("SLURM_PROCID", "0") not in ("", "0"):
        base += f"-task{env['SLURM_PROCID']}"
    if not parent:
        return base
    key = (str(parent), base)
    if key not in _CLAIMED:  # Hydra resolves the run folder more than once per process
        _CLAIMED[key] = _claim(
            os.path.join(str(parent), ".claims", f"{base}-attempt{env.get('SLURM_RESTART_COUNT', '0')}"), base
        )
    return _CLAIMED[key]


def _claim(folder: str, base: str) -> str:
    import itertools
    import os

    os.makedirs(folder, exist_ok=True)
    for k in itertools.count():
        try:
            os.close(os.open(os.path.join(folder, str(k)), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            continue
        return base if k == 0 else f"{base}-{k}"
    raise AssertionError("unreachable")


def register_resolvers() -> None:
    """``${run_id:}`` and ``${label:NAME}`` for the configs (cached: one value per config, like Hydra's ``${now:}``)."""
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("run_id"):
        OmegaConf.register_new_resolver("run_id", run_id, use_cache=True)
    if not OmegaConf.has_resolver("label"):
        # ${label:${eval.run_name}}: a run folder's name is checked before Hydra creates the folder
        OmegaConf.register_new_resolver("label", _label)


def _label(name) -> str:
    from .names import check_name

    return check_name(name, "eval.run_name", reserved=False)


register_resolvers()


def compose_cfg(config_name: str = "train", overrides=()):
    """The composed Hydra config of ``conf/<config_name>.yaml`` with ``overrides``, for scripts
    and tests that call ``train``/``evaluate`` without the command line."""
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    from omegaconf import open_dict

    conf = str(Path(__file__).resolve().parents[1] / "conf")
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        cfg = compose(config_name=config_name, overrides=list(overrides))
    if "paths" in cfg and "run_dir" in cfg.paths and "model" in cfg:
        # no Hydra runtime here to fill ${hydra:runtime.output_dir}: the folder a command-line run gets
        with open_dict(cfg):
            cfg.paths.output_dir = cfg.paths.run_dir
    return cfg
