"""scripts/normalizer_drift.py's blend: the moments of two sample sets combined equal those of their union."""

import torch


def test_blended_moments_equal_the_moments_of_the_union(load_script):
    mod = load_script("normalizer_drift")
    g = torch.Generator().manual_seed(0)
    a = 3.0 + 2.0 * torch.randn(500, 4, generator=g, dtype=torch.float64)
    b = -1.0 + 0.5 * torch.randn(300, 4, generator=g, dtype=torch.float64)
    mean, var, n = mod.blend(a.mean(0), a.var(0, unbiased=False), 500, b.mean(0), b.var(0, unbiased=False), 300)
    union = torch.cat([a, b])
    assert n == 800
    assert torch.allclose(mean, union.mean(0)) and torch.allclose(var, union.var(0, unbiased=False))
