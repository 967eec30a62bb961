"""The suggestion overlay: refused without output-error intervals, its table filled from
the designer's result, and a suggestion added to the training maneuvers with one key."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")

import numpy as np
from textual.widgets import DataTable
from tui_helpers import SIZE, settle, short_session

from auvtui.evaluate.design import DesignBasis, DesignLimits, Flight, score
from auvtui.model.maneuvers import Multisine, Step3211
from auvtui.suggest import DesignResult
from auvtui.tui.app import AuvApp
from auvtui.tui.suggestions import SuggestScreen


def _design() -> DesignResult:
    names = ("a", "b")
    basis = DesignBasis(
        None,  # type: ignore[arg-type]
        names,
        np.array([1.0, 1.0]),
        np.eye(2),
        np.zeros((2, 2)),
        dict.fromkeys(names, 1.0),
        names,
        {},
        1.0,
        0.02,
        None,
    )
    ms = [Multisine(duration_s=40.0), Step3211(surface="stern_plane", amplitude_deg=5.0, duration_s=40.0)]
    infos = [np.diag([9.0, 0.0]), np.diag([0.0, 3.0])]
    ranked = [score(basis, Flight(m, None, 1.5, 4.0, 5.0, 5.0, ()), M) for m, M in zip(ms, infos)]
    return DesignResult(basis, ranked, [], ranked[:1], DesignLimits(duration_s=40.0), (), 40.0, 2, 0.1)


async def test_suggestions_need_a_refined_run_then_add_with_one_key():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "n")
        await pilot.pause()
        assert not isinstance(app.screen, SuggestScreen)
        assert any("output-error intervals" in n.message for n in app._notifications)

        def add(m):
            return app.apply(app.workspace.save_maneuver("training", None, m.to_dict()))

        app.push_screen(SuggestScreen(_design, add))
        await settle(app, pilot)
        table = app.screen.query_one(DataTable)
        assert table.row_count == 2
        assert str(table.get_row_at(0)[1]).startswith("multisine")
        await pilot.press("down", "a")
        await settle(app, pilot)
        assert app.session.training[-1] == Step3211(surface="stern_plane", amplitude_deg=5.0, duration_s=40.0)
        assert len(app.session.training) == 2
        await pilot.press("escape")
        await pilot.pause()
        assert not isinstance(app.screen, SuggestScreen)
