"""Score checkpoints on reconstruction and on planning benefit recovered.

    python evaluate.py ckpt='checkpoints/*/model.ckpt' slice_ckpt=checkpoints/slice2d/model.ckpt
    python evaluate.py -m ckpt=checkpoints/patchgan/model.ckpt,checkpoints/gan2d3d_sa/model.ckpt
    python evaluate.py -m eval.shard=0/4,1/4,2/4,3/4 ckpt=...     # then once without eval.shard

Writes tables (CSV, Markdown, LaTeX), figures, trajectories.csv and summary.md under
outputs/evaluate/<eval.run_name>/report/<checkpoints>/; results are cached per (condition,
planner) so an interrupted run resumes.
"""

import hydra
from omegaconf import DictConfig

from evaluation.run import evaluate
from surrogates.cli import one_line_errors


@hydra.main(version_base="1.3", config_path="conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    with one_line_errors("evaluate.py"):
        evaluate(cfg)


if __name__ == "__main__":
    import sys

    from surrogates.names import check_overrides

    with one_line_errors("evaluate.py"):
        check_overrides(sys.argv[1:], ("eval.run_name",))  # before Hydra makes the run folder
    main()
