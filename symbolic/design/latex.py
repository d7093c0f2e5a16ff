"""LaTeX rendering of a `DerivedLaw` (every e_i, alpha_i, alpha_i' and u*).

Large laws are printed on their derivation graph: each named intermediate
(``e_i``, ``alpha_i``, their derivatives, and partial-derivative nodes ``w_k``) is one
line, so no line is a wall of text. ``sig`` prints as ``\\operatorname{sig}^{a}(x)``
and the patch as ``\\operatorname{sig}_{\\varpi=w}^{a}(x)`` (hooks in `symbolic.design.sig`).
"""
from __future__ import annotations

from typing import Dict, List

import sympy as sp

#: an explicit expression with more operations than this is printed via intermediates
EXPLICIT_LIMIT = 60


def _symbol_names(law) -> Dict[sp.Symbol, str]:
    names = {r: (r"y_r" if k == 0 else rf"y_r^{{({k})}}") for k, r in enumerate(law.ref_symbols)}
    names[law.dhat] = r"\hat{D}"
    names.update({it.symbol: it.latex for it in law.intermediates})
    return names


def render_latex(law) -> str:
    """Return every derived quantity of ``law`` as one LaTeX ``align`` block.

    Parameters
    ----------
    law : DerivedLaw

    Returns
    -------
    str
    """
    names = _symbol_names(law)
    tex = lambda e: sp.latex(e, symbol_names=names)  # noqa: E731
    rows: List[str] = []
    s = law.settings
    header = rf"&\text{{{law.plant.name}: }} n={law.n},\ \text{{coupling {s.coupling}}},\ \text{{singularity {s.singularity}}}"
    if law.patch_smoothness is not None:
        header += rf",\ \varpi={s.patch_width:g},\ C^{{{law.patch_smoothness}}}\text{{ patch}}"
    rows.append(header)
    if law.intermediates:
        for it in law.intermediates:
            rows.append(rf"{it.latex} &= {tex(it.definition)}")
        rows.append(rf"u^{{*}} &= {tex(law.compact['u_star'])}")
    else:
        for i, e in enumerate(law.errors):
            rows.append(rf"e_{{{i + 1}}} &= {tex(e)}")
        for i, (a, ad) in enumerate(zip(law.alphas, law.alpha_dots)):
            rows.append(rf"\alpha_{{{i + 1}}} &= {tex(a)}")
            rows.append(rf"\dot{{\alpha}}_{{{i + 1}}} &= {tex(ad)}")
        for z, rhs in zip(law.filter_states, law.filter_rhs):
            rows.append(rf"\dot{{{tex(z)}}} &= {tex(rhs)}")
        rows.append(rf"u^{{*}} &= {tex(law.u_star)}")
    return "\\begin{align}\n" + " \\\\\n".join(rows) + "\n\\end{align}\n"


__all__ = ["render_latex"]
