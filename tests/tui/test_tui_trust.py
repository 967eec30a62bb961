"""How far to trust a run, in the TUI: the adequacy verdict and the candidate model kept by
prediction in the Identification pane, everything (the candidate table among it) under
``t``, for a run of this process and for one reloaded after a relaunch."""

from __future__ import annotations

import re

import pytest

pytest.importorskip("textual")

from tui_helpers import SIZE, screen_lines, settle

from auvtui.sessions.files import load_session, save_session
from auvtui.tui.app import AuvApp
from auvtui.tui.screens import TrustScreen


def log_session():
    """trial-logs cut to two training logs and one validation log, equation error only:
    the prior, the equation-error fit and its term sets are the candidates (seconds)."""
    s = load_session("trial-logs")
    return s.replace(
        training=s.training[:2],
        validation=s.validation[:1],
        identification=s.identification.replace(refine="none", solver="ols"),
    )


def pane_text(app) -> str:
    return " ".join(str(app.query_one("#result-trust").render()).split())


async def trust_overlay(app, pilot) -> str:
    await pilot.press("3")
    await settle(app, pilot)
    await pilot.press("t")
    await settle(app, pilot)
    assert isinstance(app.screen, TrustScreen)
    lines = screen_lines(app)
    text = " ".join(str(app.screen.query_one("#trust-text").render()).split())
    await pilot.press("escape")
    await settle(app, pilot)
    assert not isinstance(app.screen, TrustScreen)
    assert max(len(line.rstrip()) for line in lines) <= SIZE[0]
    return text


async def test_the_adequacy_verdict_and_the_kept_candidate_show_before_and_after_a_relaunch(tmp_path):
    path = tmp_path / "logs.yaml"
    save_session(log_session(), path)
    app = AuvApp(load_session(path), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("r")
        await settle(app, pilot)
        res = app.workspace.result
        assert res is not None and res.adequacy is not None and res.candidates is not None
        shown = pane_text(app)
        assert shown.startswith("adequacy: "), shown
        assert f"kept: {res.candidates.chosen} (held-out " in shown
        assert "the adequacy tests, the candidate models" in shown
        live = await trust_overlay(app, pilot)
        assert res.adequacy.summary() in live
        assert "Candidate models, each flown on 1 held-out records" in live
        for score in res.candidates.ranked()[:3]:
            # a long name wraps in its table cell: the row's score and fits come between its words
            words = [re.escape(w) for w in score.name.split()]
            assert re.search(r" (?:\S+ ){0,3}".join(words), live), score.name
        await pilot.press("q")
        await pilot.pause()

    again = AuvApp(load_session(path), offer_recovery=False)
    async with again.run_test(size=SIZE) as pilot:
        await settle(again, pilot)
        assert again.workspace.shown_run == 1
        assert pane_text(again) == shown  # the same words from the kept results.yaml
        reloaded = await trust_overlay(again, pilot)
        assert reloaded == live
