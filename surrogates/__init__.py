"""wakeplan surrogates: data, networks, losses, Lightning modules, checkpoints."""

from . import config as _config  # noqa: F401  (registers the ${run_id:} config resolver)
