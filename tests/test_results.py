"""analysis.json through its records: the writer and the one reader agree, and the format before
records (``powdercloud-analysis/1``) reads as the same records that the analysis gives today."""

import json
from pathlib import Path

import pytest

from powdercloud import setups, simulation
from powdercloud.analysis import analyze_runs
from powdercloud.analysis.record import json_ready
from powdercloud.analysis.results import ANALYSIS_FORMAT, AnalysisFile, read_analysis
from powdercloud.params import PhysicalParams

FORMAT_1 = Path(__file__).parent / "data" / "analysis-format1.json"
"""Written by powdercloud at commit 6d0f651 (the last with dict results) from :func:`_runs` with ``samples=5``."""


def _runs():
    p = PhysicalParams(a_p=5e-3)
    u = p.time_unit
    out = [simulation.simulate(setups.circle(n=40, params=p, seed=s), p, 200 * 10 * u, 40 * 10 * u) for s in (0, 1)]
    out.append(simulation.simulate(setups.rectangle(n=40, params=p, seed=0), p, 200 * 10 * u, 40 * 10 * u))
    out.append(simulation.simulate(setups.triangle(n=40, params=p, seed=0), p, 200 * 4 * u, 40 * 4 * u))
    return out


def _text(analysis: AnalysisFile) -> str:
    return json.dumps(json_ready(analysis.to_dict()), sort_keys=True)


@pytest.fixture(scope="module")
def analysis():
    return analyze_runs(_runs(), samples=5).file()


def test_format_1_reads_as_todays_analysis_of_the_same_runs(analysis):
    """Every number of the old file, under the field it moved to, equals today's analysis of the same runs."""
    old = read_analysis(FORMAT_1)
    assert json.loads(FORMAT_1.read_text())["format"] == "powdercloud-analysis/1"
    assert _text(old) == _text(analysis)
    assert {g.setup for g in old.groups} == {"circle", "rectangle", "triangle"}
    assert old.groups[0].v_s == pytest.approx(old.per_run[0].v_s)


def test_analysis_file_round_trips(tmp_path, analysis):
    path = analysis.write(tmp_path)
    assert json.loads(path.read_text())["format"] == ANALYSIS_FORMAT
    back = read_analysis(tmp_path)
    assert _text(back) == _text(analysis)
    assert back.write(tmp_path / "again").read_text() == path.read_text()  # written twice, byte for byte


def test_other_formats_are_refused_with_the_way_out(tmp_path):
    (tmp_path / "analysis.json").write_text(json.dumps({"format": "powdercloud-analysis/9", "groups": []}))
    with pytest.raises(ValueError, match="powdercloud analyze"):
        read_analysis(tmp_path)
    (tmp_path / "analysis.json").write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        read_analysis(tmp_path)
