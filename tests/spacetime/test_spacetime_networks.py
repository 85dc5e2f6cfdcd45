"""Networks: the numpy inference copy agrees with Keras; the running normaliser is exact."""
import numpy as np
import pytest

from spacetime.networks import RunningNormalizer, build_mlp, mlp_forward, mlp_weights


def test_numpy_forward_matches_keras():
    model = build_mlp(7, (16, 8), 3, output_init_scale=None, seed=3, name="probe")
    x = np.random.default_rng(0).standard_normal((5, 7)).astype(np.float32)
    expected = np.asarray(model(x))
    np.testing.assert_allclose(mlp_forward(mlp_weights(model), x), expected, rtol=1e-5, atol=1e-6)


def test_small_output_init_gives_small_outputs():
    model = build_mlp(7, (16,), 3, output_init_scale=0.001, seed=0, name="actor")
    kernel = model.get_weights()[-2]
    assert np.abs(kernel).max() <= 0.001


def test_normalizer_merges_batches_exactly():
    data = np.random.default_rng(1).normal(3.0, 2.0, size=(1000, 4))
    norm = RunningNormalizer(4)
    for chunk in np.array_split(data, [10, 11, 400, 999]):
        norm.update(chunk)
    np.testing.assert_allclose(norm.mean, data.mean(axis=0))
    np.testing.assert_allclose(norm.var, data.var(axis=0))
    assert norm.count == 1000


def test_normalizer_skips_indices_and_freezes():
    norm = RunningNormalizer(3, skip=[0], max_count=10)
    norm.update(np.array([[0.5, 10.0, -2.0]] * 4) + np.arange(4)[:, None])
    out = norm.normalize(np.array([0.25, 11.5, -0.5]))
    assert out[0] == pytest.approx(0.25)          # phase passes through
    assert out[1] == pytest.approx(0.0, abs=1e-6)  # the mean maps to 0
    norm.update(np.zeros((20, 3)))  # 4 + 20 > 10: frozen before this batch? no: count 4 < 10
    frozen = norm.state_dict()
    norm.update(np.ones((5, 3)) * 100)  # count 24 >= 10: ignored
    np.testing.assert_array_equal(norm.mean, frozen["mean"])


def test_normalizer_round_trip():
    norm = RunningNormalizer(3, skip=[0], max_count=1e6, clip=5.0)
    norm.update(np.random.default_rng(2).random((50, 3)))
    back = RunningNormalizer.from_state_dict(norm.state_dict())
    x = np.random.default_rng(3).random((4, 3))
    np.testing.assert_array_equal(back.normalize(x), norm.normalize(x))
    assert back.count == norm.count and back.clip == 5.0
