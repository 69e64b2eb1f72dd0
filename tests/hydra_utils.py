from pathlib import Path

from hydra import compose, initialize_config_dir

import surrogates  # noqa: F401  (config resolvers)

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def compose_cfg(config_name="train", overrides=()):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name=config_name, overrides=list(overrides))
