"""Typeset forms of the certificate's conditions (Lemma 1, Lemmas 2-4, Theorem 1, Remark 2,
Assumptions 1-2, the observers of Sec. IV, the consistency of (6), (15), (20)), for the reports.

A condition's ``relation`` in the certificate is plain text (``sup|e_dv| <= varrho``), which
reads well in a terminal and in JSON.  :func:`relation_tex` gives the same relation as TeX, in
the subset of TeX that matplotlib's mathtext typesets (what the reports render to pictures at
build time, :mod:`drmpc_verify.report.html`).  The TeX lives here, in the presentation layer,
not in the certificate: the certificate JSON (schema 1.1) is unchanged.  The forms avoid a bare
``|`` (a Markdown table would split the cell there): absolute values are ``\\vert``, norms
``\\Vert``.  Public entry point: :func:`relation_tex`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["RELATION_TEX", "relation_tex", "relation_math"]

_K_INTERVAL = (
    r"k_{i} \in \left(\frac{1 - \sqrt{1 - 4 p_{i} q_{i}}}{2 p_{i}},"
    r"\ \frac{1 + \sqrt{1 - 4 p_{i} q_{i}}}{2 p_{i}}\right)"
)
_HELD_LHS = r"\varrho + \delta \sup\vert \dot d_v\vert / 2"

#: TeX of each condition's relation, by condition id; an id whose relation depends on the design
#: (the observer type) maps the plain-text relation to its TeX.
RELATION_TEX: dict[str, str | dict[str, str]] = {
    # Lemma 1 and the terminal ingredients (11)-(13)
    "lemma1.pq1": r"p_1 q_1 < 1/4",
    "lemma1.pq2": r"p_2 q_2 < 1/4",
    "lemma1.k1": _K_INTERVAL.replace("{i}", "{1}"),
    "lemma1.k2": _K_INTERVAL.replace("{i}", "{2}"),
    "lemma1.vr": r"\vert v_r\vert < a_{\mathrm{eff}} / \sqrt{2}",
    "lemma1.eq11": r"\sup_{\Vert p\Vert \leq r}\ \frac{\Vert k\Vert r + \sqrt{2}\,\vert v_r\vert"
    r" + \varrho}{a} \leq 1",
    "lemma1.eq12": r"\lambda_{\max}\left(\nabla_p^2 (\dot g + L)\right)"
    r" = 2 \max_i\,(p_i k_i^2 - k_i + q_i) \leq 0",
    "lemma2.lipschitz": r"\sup_{(26)}\ \Vert \partial (B_1 u) / \partial\theta\Vert"
    r" = \sup_{(26)} \sqrt{v^2 + \rho^2 w^2} \leq a",
    # Lemmas 3-4 and the terminal radius
    "lemma3.1": r"\varrho \leq e^{-aT} (r - \epsilon) / \delta",
    "lemma3.1_held": _HELD_LHS + r" \leq e^{-aT} (r - \epsilon) / \delta",
    "lemma3.2": r"\epsilon \geq r (T - \delta) / T",
    "lemma3.2_held": _HELD_LHS + r" \leq e^{-aT} r / (T - \delta)",
    "lemma4": r"\ln(r / \epsilon) \leq k \delta,\ k = \min(k_1, k_2)",
    "eps_lt_r": r"\epsilon < r = (a - \varrho)(1 - \lambda_r) / \Vert k\Vert",
    # Theorem 1, Remark 2, Assumptions 1-2
    "theorem1.1": r"\eta \leq \varrho",
    "theorem1.2": r"\eta\ \sup_t \Vert e^{(W - LC)t}\Vert \leq \varrho",
    "remark2": r"\sup\vert \hat d_v\vert \leq \varrho",
    "assumption1": r"\sup_t \vert d_v(t)\vert \leq \eta",
    "assumption2": r"\Vert d\Vert \leq \eta / \Vert C\Vert",
    # the observers of Sec. IV
    "observer.hurwitz": {
        "-L1 < 0": r"-l_1 B_2 = -L_1 < 0",
        "max Re eig(W - L C) < 0": r"\max\ \mathrm{Re}\,\lambda(W - LC) < 0",
    },
    "observer.detectable": r"\min_{\lambda}\ \sigma_{\min}\left([\lambda I - W;\ C]\right) > 0",
    "observer.dob14_error_bound": r"\sup\vert \dot d_v\vert / L_1 \leq \eta",
    "observer.error_within_varrho": r"\sup_t \vert e_{dv}(t)\vert \leq \varrho",
    # the consistency of the equations (floating point, tolerances as stated)
    "consistency.eq6": r"\min_{\mathrm{convention}}\ \max_{40\ \mathrm{points}}"
    r" \Vert \dot p_{rf} - (6)\Vert_\infty \leq 10^{-12}",
    "consistency.eq15": r"\max\ \vert \dot e_{dv} - (15)\vert \leq 10^{-12} (1 + L_1)^2",
    "consistency.eq20": r"\max\ \Vert \dot e_d - (20), (22)\Vert_\infty"
    r" \leq 10^{-12} (1 + \max_i \vert L_i\vert)^2 (1 + \max_j c_j)",
    "consistency.matched": r"\max_{\theta, d}\ \Vert B_1(\theta) [d, 0]^T - B_2(\theta) d\Vert_\infty"
    r" \leq 10^{-12}",
    # the printed numbers (informational checks)
    "observer.printed_gain_poles": r"\max\ \vert \lambda(W - L_{\mathrm{printed}} C)"
    r" - \lambda_{\mathrm{requested}}\vert \leq \mathrm{tol}",
    "observer.printed_gain_rounding": r"\max\ \vert L_{\mathrm{printed}} - L_{\mathrm{placed}}\vert"
    r" \leq 0.5 \cdot 10^{-\mathrm{digits}}",
    "robot.printed_b": r"\vert a / \rho - b_{\mathrm{printed}}\vert"
    r" \leq 0.5 \cdot 10^{-\mathrm{digits}}",
}


def relation_tex(condition: Mapping[str, Any] | Any) -> str | None:
    """The TeX of a condition's relation, or ``None`` when none is known.

    Parameters
    ----------
    condition : ConditionCheck or dict
        A condition of a certificate (its ``id`` and ``relation`` are read), as a record or
        as its ``to_dict()``.

    Returns
    -------
    str or None
        TeX without the ``$`` delimiters, in matplotlib mathtext's subset.
    """
    if isinstance(condition, Mapping):
        cid, relation = str(condition["id"]), str(condition["relation"])
    else:
        cid, relation = condition.id, condition.relation
    form = RELATION_TEX.get(cid)
    if isinstance(form, dict):
        return form.get(relation)
    return form


def relation_math(condition: Mapping[str, Any] | Any) -> str:
    """The relation for a Markdown cell: ``$TeX$`` (typeset by the report builder), or the plain
    relation in a code span when no TeX form is known."""
    tex = relation_tex(condition)
    if tex is not None:
        return f"${tex}$"
    plain = condition["relation"] if isinstance(condition, Mapping) else condition.relation
    return f"`{plain}`"
