import pytest
import torch

from surrogates.config import instantiate_safe
from tests.hydra_utils import compose_cfg

MODELS = ["slice2d", "patchgan", "gan2d3d_sa"]


@pytest.mark.parametrize("R", [32, 64])
@pytest.mark.parametrize("model", MODELS)
def test_every_model_config_has_the_right_shapes(model, R):
    cfg = compose_cfg(overrides=[f"model={model}", f"data.resolution={R}"])
    G = instantiate_safe(cfg.model.generator)
    D = instantiate_safe(cfg.model.discriminator)
    B = 2
    speed, angle = torch.tensor([0.5, 4.5]), torch.tensor([0.0, 45.0])
    with torch.no_grad():
        if model == "slice2d":
            out = G(speed, angle)
            assert out.shape == (B, 2, R, R)
            assert D(out, speed, angle).shape == (B, 1, R // 8, R // 8)
        else:
            s = torch.ones(B, 1, R, R)
            out = G(s, s, speed, angle)
            assert out.shape == (B, 1, R, R, R)
            assert D(out, speed, angle).shape == (B, 1, 4, 4, 4)
    assert torch.isfinite(out).all()


def test_patchgan_first_projection_is_small():
    cfg = compose_cfg(overrides=["model=patchgan", "data.resolution=64"])
    G = instantiate_safe(cfg.model.generator)
    total = sum(p.numel() for p in G.parameters())
    proj = sum(p.numel() for p in G.project.parameters())
    assert proj < 0.5 * total, f"projection {proj} of {total} parameters"


def test_latent_changes_output_and_condition_matters():
    cfg = compose_cfg(overrides=["model=patchgan", "data.resolution=32"])
    G = instantiate_safe(cfg.model.generator).eval()
    s = torch.ones(1, 1, 32, 32)
    with torch.no_grad():
        a = G(s, s, torch.tensor([2.0]), torch.tensor([10.0]), torch.zeros(1, 128))
        b = G(s, s, torch.tensor([2.0]), torch.tensor([10.0]), torch.ones(1, 128))
        c = G(s, s, torch.tensor([2.0]), torch.tensor([40.0]), torch.zeros(1, 128))
    assert not torch.allclose(a, b) and not torch.allclose(a, c)


def test_instantiate_refuses_foreign_targets():
    with pytest.raises(ValueError, match="_target_"):
        instantiate_safe({"_target_": "os.system", "command": "true"})


@pytest.mark.slow
def test_gan2d3d_forward_at_128_under_3gb():
    import subprocess
    import sys

    code = (
        "import torch\n"
        "from surrogates.networks.gan2d3d import Gan2D3DGenerator\n"
        "G = Gan2D3DGenerator(128).eval(); s = torch.ones(1, 1, 128, 128)\n"
        "base = int(open('/proc/self/status').read().split('VmRSS:')[1].split()[0])\n"
        "with torch.no_grad(): out = G(s, s, torch.tensor([2.0]), torch.tensor([20.0]))\n"
        "assert out.shape == (1, 1, 128, 128, 128)\n"
        # VmHWM, the peak of this process's own memory map: ru_maxrss also counts the parent's
        # peak when the child was started by vfork (CPython's subprocess does), i.e. pytest's
        "print((int(open('/proc/self/status').read().split('VmHWM:')[1].split()[0]) - base) / 1024)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    extra_mb = float(res.stdout.split()[-1])
    assert extra_mb < 3 * 1024, f"2D3DGAN-SA forward at 128^3 took {extra_mb:.0f} MB over the model"


@pytest.mark.parametrize("model", ["patchgan", "gan2d3d_sa"])
def test_activation_checkpointing_gives_the_same_gradients(model):
    """Recomputing the blocks in backward trades time for memory, not maths."""
    from hydra.utils import instantiate

    from tests.hydra_utils import compose_cfg

    grads = []
    for ck in (False, True):
        cfg = compose_cfg(
            overrides=[f"model={model}", "data.resolution=32", f"model.generator.checkpoint_activations={ck}"]
        )
        torch.manual_seed(0)
        G = instantiate(cfg.model).generator.train()
        torch.manual_seed(1)
        h, v, z = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32), torch.randn(2, 128)
        G(h, v, torch.tensor([1.0, 3.0]), torch.tensor([0.0, 40.0]), z).square().mean().backward()
        grads.append(torch.cat([p.grad.flatten() for p in G.parameters() if p.grad is not None]))
    assert grads[0].numel() == grads[1].numel() and torch.allclose(grads[0], grads[1], rtol=1e-5, atol=1e-7)


def test_about_freestream_sums_in_float32():
    from surrogates.networks.blocks import about_freestream

    r = torch.full((1, 1, 2, 2, 2), 0.01, dtype=torch.bfloat16)
    out = about_freestream(r, r)
    assert out.dtype == torch.float32
    # 1 + 0.02 is not a bf16 value (its step near 1 is 2^-7); float32 keeps it to bf16's rounding of 0.01
    torch.testing.assert_close(out, torch.full_like(out, 1.0 + 2 * float(r.flatten()[0].float())), atol=1e-7, rtol=0)
    assert float(out.flatten()[0].bfloat16().float()) != float(out.flatten()[0])


def _bf16_rounded_share(out: torch.Tensor) -> float:
    """Share of the voxels whose value is exactly a bf16 number."""
    return float((out == out.bfloat16().float()).float().mean())


@pytest.mark.parametrize("model", MODELS + ["patchgan_grown"])
def test_under_bf16_autocast_the_field_is_not_rounded_to_bf16(model):
    """bf16 has 8 significant bits: near v / U = 1 its step is 0.0078 U, coarser than a RANS
    wake's deficit at 128^3; the generators add their residual to the free stream in float32."""
    R = 32
    extra = ["model.generator.base_resolution=16"] if model == "patchgan_grown" else []
    cfg = compose_cfg(overrides=[f"model={model}", f"data.resolution={R}", *extra])
    torch.manual_seed(0)
    G = instantiate_safe(cfg.model.generator).eval()
    speed, angle = torch.tensor([0.5, 4.5]), torch.tensor([0.0, 45.0])
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        out = G(speed, angle) if model == "slice2d" else G(torch.ones(2, 1, R, R), torch.ones(2, 1, R, R), speed, angle)
    assert out.dtype == torch.float32
    assert _bf16_rounded_share(out) < 0.5, f"{model}: {_bf16_rounded_share(out):.0%} of the voxels are bf16 values"
