"""Campaign distributions as a registry: an unknown kind is exit 2 naming its field, and a new
kind is one registration that validation, the centre and the draws all use."""

from __future__ import annotations

import pytest

from fodesign.cli import main
from fodesign.errors import EXIT_INVALID_INPUT
from fodesign.sweep import load_campaign
from fodesign.sweep.distributions import DISTRIBUTIONS, DistributionKind
from fodesign.sweep.draw import case_at
from tests.sweep.conftest import write_campaign

CAMPAIGN = """
name: d
base: repaired
t_end: 0.2
step: 0.002
cases: 3
vary:
  controller.sign_k: {KIND}
"""


def test_unknown_kind_is_exit_2_naming_the_field(tmp_path, capsys):
    path = write_campaign(tmp_path, CAMPAIGN.replace("{KIND}", "{lognormal: [0, 1]}"))
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_INVALID_INPUT and len(err) == 1
    assert err[0].startswith("fodesign: error: vary.controller.sign_k: expected exactly one of")
    assert "'uniform'" in err[0] and "lognormal" in err[0]
    assert not (tmp_path / "out").exists()


@pytest.fixture
def shifted():
    """``shifted: [x]``: always x + 1 (a kind whose centre and draws are checkable)."""

    def validate(args, field, size):
        if not (isinstance(args, list) and len(args) == 1):
            raise ValueError(f"{field}: expected [x]")
        return (float(args[0]),)

    DISTRIBUTIONS.register("shifted", DistributionKind(
        validate=validate,
        center=lambda args, size, option: args[0] + 1,
        sample=lambda args, size, rng: args[0] + 1 + 0 * rng.uniform(),
    ))  # fmt: skip
    try:
        yield "shifted"
    finally:
        DISTRIBUTIONS.unregister("shifted")


def test_a_registered_kind_is_validated_centred_and_drawn(tmp_path, shifted):
    camp = load_campaign(write_campaign(tmp_path, CAMPAIGN.replace("{KIND}", "{shifted: [7]}")))
    assert [v.kind for _, v in camp.vary] == ["shifted"] and camp.vary[0][1].args == (7.0,)
    values = {case_at(camp, i).parameters["controller.sign_k"] for i in range(camp.n_cases)}
    assert values == {8.0}
    with pytest.raises(ValueError, match="registered already"):
        DISTRIBUTIONS.register("shifted", DISTRIBUTIONS["uniform"])
