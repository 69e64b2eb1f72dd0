"""GPU checks: skipped without a CUDA device (CI and this project's own machines have none).

Run on a GPU machine with ``pytest -m gpu``; ``python benchmarks/training.py --gpu-check`` prints the
timings and memory figures.
"""

import pytest
import torch

from surrogates import metrics as L

pytestmark = [pytest.mark.gpu, pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device visible")]


@pytest.mark.parametrize("model", ["slice2d", "patchgan", "gan2d3d_sa"])
def test_one_training_batch_per_model_on_the_gpu(small_dataset, tmp_path, model):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg(
        overrides=[
            f"model={model}",
            "trainer=gpu",
            "debug=fdr",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            "data.batch_size=2",
            f"paths.root_dir={tmp_path}",
        ]
    )
    _, objs = train(cfg)
    assert objs["trainer"].accelerator.__class__.__name__ == "CUDAAccelerator"
    assert next(objs["model"].generator.parameters()).is_cuda


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float16])
def test_ssim_parity_under_autocast_on_the_gpu(dtype):
    x = 1 + 0.05 * torch.randn(1, 1, 32, 32, 32, device="cuda")
    y = x + 0.02 * torch.randn_like(x)
    ref = float(L.ssim(x.double(), y.double()))
    with torch.autocast("cuda", dtype=dtype):
        assert float(L.ssim(x, y)) == pytest.approx(ref, abs=1e-4)


def test_pipeline_on_cuda_matches_the_cpu(tiny_checkpoints):
    from surrogates.inference.pipeline import SurrogatePipeline

    cpu = SurrogatePipeline(
        tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], "cpu", allow_extrapolation=True
    ).predict(2.0, 20.0)
    gpu = SurrogatePipeline(
        tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], "cuda", allow_extrapolation=True
    ).predict(2.0, 20.0)
    assert abs(cpu.velocity - gpu.velocity).max() < 1e-3 * max(1.0, abs(cpu.velocity).max())
    # the cached CPU module was not moved by the GPU pipeline
    again = SurrogatePipeline(
        tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], "cpu", allow_extrapolation=True
    )
    assert not next(again.volume_net.parameters()).is_cuda


def test_reconstruction_scores_on_cuda_match_the_cpu(rng):
    import numpy as np

    from evaluation.score.reconstruction import field_scores

    truth = (1 + 0.05 * rng.standard_normal((48, 48, 48))).astype(np.float32)
    pred = truth + 0.02 * rng.standard_normal(truth.shape).astype(np.float32)
    solid = np.zeros(truth.shape, bool)
    solid[20:28, 20:28, 20:28] = True
    wake = np.zeros(truth.shape, bool)
    wake[28:, 16:32, 16:32] = True
    cpu = field_scores(pred, truth, solid, wake)
    gpu = field_scores(pred, truth, solid, wake, device="cuda")
    for k, v in vars(cpu).items():
        assert getattr(gpu, k) == pytest.approx(v, rel=1e-4, abs=1e-5), k
