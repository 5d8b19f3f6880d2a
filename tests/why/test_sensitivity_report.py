"""The paper's report shows the exact sensitivities (chatterlab.why) for "the assumptions that matter most"
where the stored central differences agree with them, and keeps (and marks) the differences where not."""

import re

from numpy.testing import assert_allclose

from chatterlab.why import sensitivities


def _shown(text: str, path: str) -> tuple[str, str]:
    match = re.search(rf"<code>{re.escape(path)}</code> \(([^ ]+) grooving, ([^ ]+) turning\)", text)
    assert match, path
    return match.group(1), match.group(2)


def test_matter_most_uses_the_exact_values_where_they_agree(paper_quick_out, paper_quick):
    text = (paper_quick_out.folder / "report.html").read_text(encoding="utf-8")
    assert "Exact derivatives at the limiting lobe minimum" in text
    turning = sensitivities(paper_quick.model, cut=paper_quick.model.cuts["turning"], paths=["material.E.value"])
    stored = {row["path"]: row for row in paper_quick.model.data["calibration"]["sensitivity"]}
    # Turning: the stored ×/÷1.1 difference of E (+0.088) agrees with the exact value, which is shown.
    e = turning.get("material.E.value").d_ln_b_d_ln_p
    assert_allclose(e, stored["material.E.value"]["turning"], atol=0.05)
    assert _shown(text, "material.E.value")[1] == f"{e:+.2f}"
    # Grooving sits on the 248/158 Hz switch: the ±10 % difference of the bolt torsion (+1.55) spans it,
    # the exact derivative at the limiting minimum is negative, so the difference is kept and marked.
    grooving = sensitivities(paper_quick.model, paths=["tool_holder.bolt_torsion.value"])
    assert grooving.switching and grooving.get("tool_holder.bolt_torsion.value").d_ln_b_d_ln_p < 0
    assert (
        _shown(text, "tool_holder.bolt_torsion.value")[0]
        == f"{stored['tool_holder.bolt_torsion.value']['grooving']:+.2f}†"
    )
