"""Regression suite cases are typed (issue 25): ``CaseSettings`` validated once, read as the mapping reports record."""

from __future__ import annotations

import json

import pytest

from renderer.errors import RendererError
from renderer.products.regression.suite import DEFAULTS, Case, CaseSettings, load_suite


def test_case_settings_fill_in_the_defaults_and_read_as_a_mapping() -> None:
    s = CaseSettings.from_table({"spp": 8, "width": 20}, "case 'a'")
    assert (s.spp, s.width, s.height, s.criterion) == (8, 20, DEFAULTS["height"], DEFAULTS["criterion"])
    assert s["spp"] == 8 and list(s.keys()) == list(DEFAULTS)  # the order the report's headers record
    assert json.loads(json.dumps(dict(s)))["width"] == 20
    with pytest.raises(KeyError):
        s["nope"]


@pytest.mark.parametrize("table, message", [
    ({"spp": 0}, "case 'a': `spp`: expected an integer >= 1, got 0"),
    ({"seed": -1}, "case 'a': `seed`"),
    ({"alpha": 1.5}, "case 'a': `alpha`: expected a significance level in (0, 1), got 1.5"),
    ({"criterion": "vibes"}, "case 'a': `criterion`"),
    ({"colour": 1}, "case 'a': unknown setting(s) ['colour']"),
])
def test_case_settings_are_refused_in_one_line_naming_the_key(table: dict, message: str) -> None:
    with pytest.raises(RendererError) as e:
        CaseSettings.from_table(table, "case 'a'")
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_case_given_a_table_validates_it(tmp_path) -> None:
    c = Case("a", "cornell-box", "pinhole", tmp_path / "a.exr", {"spp": 4})
    assert isinstance(c.settings, CaseSettings) and c.settings.spp == 4
    with pytest.raises(RendererError, match="case 'b': `width`"):
        Case("b", "cornell-box", "pinhole", tmp_path / "b.exr", {"width": "wide"})
    suite = tmp_path / "suite.toml"
    suite.write_text('[defaults]\nspp = 16\n\n[[case]]\nname = "c"\nscene = "markers"\ncamera = "pinhole"\n'
                     'reference = "c.exr"\nseed = 3\n')
    (case,) = load_suite(suite)
    assert (case.settings.spp, case.settings.seed, case.settings.ref_seed) == (16, 3, DEFAULTS["ref_seed"])
