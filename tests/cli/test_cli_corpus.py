"""Every bad input is one clear error: the generated corpus of ``_corpus.py`` (no binaries in
git), run through ``softgrasp.cli.main`` with the simulator replaced by a guard."""

import pytest
from _corpus import CASES, CaseUnavailable, judge, names_the_problem, run_case

from softgrasp.cli import COMMANDS


def test_the_corpus_covers_every_command():
    assert len(CASES) >= 150
    assert {c.command for c in CASES} == {name for name, _, _ in COMMANDS}
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("item", CASES, ids=lambda c: c.name)
def test_bad_input_is_one_clear_error(item, tmp_path):
    try:
        outcome = run_case(item, tmp_path)
    except CaseUnavailable as error:
        pytest.skip(str(error))
    verdict, reason = judge(item, outcome, tmp_path)
    assert verdict == "clear", (f"{verdict}: {reason}\n--- stdout\n{outcome.stdout[-2000:]}\n"
                                f"--- stderr\n{outcome.stderr[-2000:]}")
    assert names_the_problem(item, outcome), (item.match, outcome.stderr)
