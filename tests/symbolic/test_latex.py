"""Tests of the LaTeX rendering (symbolic/design/latex.py)."""
from __future__ import annotations

import pytest

from random_plants import random_plant, random_reference
from symbolic.design.backstepping import derive
from symbolic.design.latex import render_latex
from symbolic.problem.settings import ControllerSettings


@pytest.mark.parametrize("singularity", ["patched", "filter"])
def test_every_quantity_is_rendered(singularity):
    law = derive(random_plant(3, 2, True), random_reference(2), ControllerSettings(singularity=singularity))
    out = render_latex(law)
    assert out.startswith("\\begin{align}") and out.rstrip().endswith("\\end{align}")
    for name in ("e_{1}", "e_{2}", "e_{3}", r"\alpha_{1}", r"\alpha_{2}", r"\dot{\alpha}_{1}", "u^{*}"):
        assert name in out, name
    assert "Dummy" not in out and "r_{0}" not in out
    assert out.count("{") == out.count("}")
    if singularity == "patched":
        assert r"\operatorname{sig}_{\varpi=0.02}^{0.6}" in out
    else:
        assert r"\operatorname{sig}^{0.6}" in out
    # no wall of text: each line stays short because big expressions are named
    assert max(len(line) for line in out.splitlines()) < 2000
