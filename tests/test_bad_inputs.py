"""Every bad input a reader is likely to pass raises a clear error naming the argument."""

import numpy as np
import pytest
import torch

from lfdbook.control import pid
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.phases import PositionalEncoding
from lfdbook.profiles import get_profile
from lfdbook.training import ContextTargetSampler, fit, load_model, save_checkpoint

torch.manual_seed(0)
CNMP1 = CNMP(d_y=1, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))
CNMP_G = CNMP(d_y=1, d_gamma=2, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))
CNEP1 = CNEP(d_y=1, n_experts=2, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))
DEMOS = synthetic.bimodal_sinusoids(3, 20, rng=np.random.default_rng(0))
Q = np.linspace(0, 1, 5)
OK_T, OK_Y = np.array([0.1, 0.4]), np.array([[0.2], [0.3]])


def _corrupt_checkpoint(tmp_path):
    save_checkpoint(tmp_path / "m", CNMP1)
    (tmp_path / "m.pt").write_bytes(b"this is not a checkpoint")
    load_model(tmp_path / "m")


def _mismatched_checkpoint(tmp_path):
    save_checkpoint(tmp_path / "m", CNMP1)
    other = CNMP(d_y=1, encoder_widths=(8,), latent_dim=8, decoder_widths=(16,))
    torch.save({"model": other.state_dict()}, tmp_path / "m.pt")
    load_model(tmp_path / "m")


CASES = [
    ("obs_y of wrong rank", lambda _: CNMP1.predict(OK_T, np.array([0.2, 0.3]), Q),
     ValueError, "obs_y must have 2 or 3 dimensions"),
    ("NaN in obs_y", lambda _: CNMP1.predict(OK_T, np.array([[np.nan], [0.3]]), Q),
     ValueError, "obs_y contains NaN"),
    ("inf in query_t", lambda _: CNMP1.predict(OK_T, OK_Y, np.array([0.1, np.inf])),
     ValueError, "query_t contains NaN or infinite"),
    ("empty context", lambda _: CNMP1.predict(np.zeros(0), np.zeros((0, 1)), Q),
     ValueError, "obs_y is empty"),
    ("obs_t outside [0, 1]", lambda _: CNMP1.predict(np.array([0.1, 40.0]), OK_Y, Q),
     ValueError, r"obs_t must lie in \[0, 1\]"),
    ("query_t outside [0, 1]", lambda _: CNMP1.predict(OK_T, OK_Y, Q - 0.5),
     ValueError, r"query_t must lie in \[0, 1\]"),
    ("mismatched obs_t and obs_y", lambda _: CNMP1.predict(np.array([0.1]), OK_Y, Q),
     ValueError, "obs_t must have shape"),
    ("wrong output dimension", lambda _: CNMP1.predict(OK_T, np.zeros((2, 3)), Q),
     ValueError, "obs_y must have size 1 in its last dimension"),
    ("text instead of numbers", lambda _: CNMP1.predict(["a", "b"], OK_Y, Q),
     TypeError, "obs_t must be a numeric array"),
    ("context for a model without task parameters",
     lambda _: CNMP1.predict(OK_T, OK_Y, Q, context=[1.0]), ValueError, "d_gamma=0"),
    ("missing context", lambda _: CNMP_G.predict(OK_T, OK_Y, Q), ValueError, "context="),
    ("context of the wrong size", lambda _: CNMP_G.predict(OK_T, OK_Y, Q, context=[1.0]),
     ValueError, "context must have size 2"),
    ("a batch row with an all-false mask",
     lambda _: CNMP1.predict(np.stack([OK_T, OK_T]), np.stack([OK_Y, OK_Y]), np.stack([Q, Q]),
                             obs_mask=np.array([[1, 1], [0, 0]])), ValueError, "empty context"),
    ("unknown CNEP mode", lambda _: CNEP1.predict(OK_T, OK_Y, Q, mode="vote"),
     ValueError, "mode must be 'wta' or 'moe'"),
    ("n_max < 1", lambda _: ContextTargetSampler(DEMOS, batch_size=2, n_max=0, m_max=2),
     ValueError, "n_max must be at least 1"),
    ("n_max + m_max beyond the trajectory",
     lambda _: ContextTargetSampler(DEMOS, batch_size=2, n_max=15, m_max=10),
     ValueError, "n_max \\+ m_max = 25 exceeds the 20 time steps"),
    ("batch_size 0", lambda _: ContextTargetSampler(DEMOS, batch_size=0, n_max=2, m_max=2),
     ValueError, "batch_size must be at least 1"),
    ("K < 1", lambda _: CNEP(n_experts=0), ValueError, "n_experts must be at least 1"),
    ("non-integer K", lambda _: CNEP(n_experts=2.5), TypeError, "n_experts must be an integer"),
    ("positional encoding of dimension 0", lambda _: PositionalEncoding(dim=0),
     ValueError, "dim must be at least 1"),
    ("unknown profile", lambda _: get_profile("medium"), ValueError, "unknown PROFILE"),
    ("negative learning rate", lambda _: fit(CNMP1, DEMOS, n_iters=1, lr=-1.0, n_max=2,
                                             m_max=2, progress=False),
     ValueError, "lr must be a finite number > 0"),
    ("model and data dimensions differ",
     lambda _: fit(CNMP(d_y=2), DEMOS, n_iters=1, n_max=2, m_max=2, progress=False),
     ValueError, "the model expects d_y=2"),
    ("resume without a checkpoint path",
     lambda _: fit(CNMP1, DEMOS, n_iters=1, n_max=2, m_max=2, resume=True, progress=False),
     ValueError, "resume=True needs checkpoint"),
    ("corrupt checkpoint", _corrupt_checkpoint, ValueError, "corrupt"),
    ("checkpoint that does not match its config", _mismatched_checkpoint, ValueError,
     "does not match its config"),
    ("demonstrations of wrong rank", lambda _: Demonstrations(np.zeros((4, 10))),
     ValueError, "Y must have 3 dimensions"),
    ("demonstration times outside [0, 1]",
     lambda _: Demonstrations(np.zeros((2, 3, 1)), t=[0.0, 1.0, 2.0]),
     ValueError, r"t must lie in \[0, 1\]"),
    ("demonstration times of the wrong length",
     lambda _: Demonstrations(np.zeros((2, 3, 1)), t=[0.0, 1.0]), ValueError, "t has 2 times"),
    ("context rows do not match the demonstrations",
     lambda _: Demonstrations(np.zeros((2, 3, 1)), context=np.zeros((3, 1))),
     ValueError, "context must have shape"),
    ("PID via points of the wrong width",
     lambda _: pid.pid_via_points(np.zeros((5, 2)), np.linspace(0, 1, 5), [0.5], [[1.0]]),
     ValueError, r"via_y must have shape \(1, 2\)"),
]


def test_there_are_at_least_fifteen_distinct_cases():
    assert len({name for name, *_ in CASES}) == len(CASES) >= 15


@pytest.mark.parametrize("name,call,exc,match", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_a_clear_error(name, call, exc, match, tmp_path):
    with pytest.raises(exc, match=match):
        call(tmp_path)


def test_shared_checks_name_the_argument():
    from lfdbook.validation import check_bool, check_choice, check_generator, check_instance

    assert check_choice("side", "left", ("left", "right")) == "left"
    with pytest.raises(ValueError, match=r"side must be one of \('left', 'right'\), got 'up'"):
        check_choice("side", "up", ("left", "right"))
    with pytest.raises(ValueError, match=r"method must be one of \['a', 'b'\], got None"):
        check_choice("method", None, ["a", "b"])
    rng = np.random.default_rng(0)
    assert check_generator("rng", rng) is rng
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator, got int"):
        check_generator("rng", 0)
    assert check_instance("d", {}, dict, "a dict") == {}
    with pytest.raises(TypeError, match="d must be a dict, got list"):
        check_instance("d", [], dict, "a dict")
    assert check_bool("legend", np.bool_(True)) is True
    with pytest.raises(TypeError, match="legend must be True or False, got 1"):
        check_bool("legend", 1)
