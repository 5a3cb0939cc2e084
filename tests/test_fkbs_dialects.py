"""Rule bases written for jFuzzyLogic and fuzzylite read as those engines read them.

The example files under tests/data/fkbs/dialects are written for these tests. Expected values are
worked out by hand from each engine's documented semantics, or by a second method (a fine
numerical integration) where a centroid is involved.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fkbs
from fkbs import ExportError, FileFormatError, RuleSyntaxError
from fkbs.dialects import detect_fcl

DATA = Path(__file__).resolve().parent / "data/fkbs/dialects"
TIPS = DATA / "tips_jfuzzylogic.fcl"
DIMMER_FLL = DATA / "dimmer.fll"
DIMMER_FCL = DATA / "dimmer_fuzzylite.fcl"
COMFORT = DATA / "comfort_fuzzylite.fis"


def _gauss(x, m, s):
    return math.exp(-((x - m) ** 2) / (2 * s * s))


def _tri(x, a, b, c):
    return np.clip(np.minimum((x - a) / (b - a), (c - x) / (c - b)), 0, 1)


def _centroid(x, y):
    return float((x * y).sum() / y.sum())


# ------------------------------------------------------------------------------ jFuzzyLogic
def test_a_jfuzzylogic_file_is_told_by_its_signs_and_every_block_loads():
    assert detect_fcl(TIPS.read_text())[0] == "jfuzzylogic"
    engines = fkbs.load_all(TIPS)
    assert list(engines) == ["tip_mamdani", "tip_singletons"]
    assert {e.dialect for e in engines.values()} == {"jfuzzylogic"}
    with pytest.raises(FileFormatError, match="2 function blocks .*tip_mamdani, tip_singletons"):
        fkbs.load(TIPS)
    assert fkbs.load(TIPS, block="tip_singletons").name == "tip_singletons"
    with pytest.raises(FileFormatError, match="no function block 'tip'"):
        fkbs.load(TIPS, block="tip")


def test_jfuzzylogic_derives_a_missing_range_from_its_terms():
    e = fkbs.load(TIPS, block="tip_mamdani")
    # gaussians count mean +- 4 sigma; the triangles and points their supports
    assert (e.input("service").minimum, e.input("service").maximum) == (-6.0, 16.0)
    assert (e.input("food").minimum, e.input("food").maximum) == (0.0, 10.0)
    assert (e.output("tip").minimum, e.output("tip").maximum) == (0.0, 30.0)
    assert any("range [-6, 16] from its terms" in n for n in e.notes)


def test_without_accu_jfuzzylogic_adds_the_implied_sets_up():
    e = fkbs.load(TIPS, block="tip_mamdani")
    service, food = 3.0, 8.0
    poor, good = _gauss(service, 0, 1.5), _gauss(service, 5, 1.5)
    excellent, delicious = _gauss(service, 10, 1.5), (food - 7) / 2
    x = np.linspace(0, 30, 600001)
    summed = (
        np.minimum(poor, _tri(x, 0, 5, 10))
        + np.minimum(good, _tri(x, 5, 15, 25))
        + np.minimum(min(excellent, delicious), _tri(x, 20, 25, 30))
    )
    got = e.evaluate({"service": service, "food": food}).outputs["tip"]
    assert got == pytest.approx(_centroid(x, summed), abs=1e-6)
    # the same file read as IEC FCL takes the maximum instead, which differs here
    iec = fkbs.load(TIPS, dialect="iec", block="tip_mamdani")
    assert abs(iec.evaluate({"service": service, "food": food}).outputs["tip"] - got) > 0.05


def test_jfuzzylogic_cogs_accumulates_each_singleton_and_reads_and_or_left_to_right():
    e = fkbs.load(TIPS, block="tip_singletons")
    r = e.evaluate({"service": 4}, trace=True)
    # poor 0.2, good 0.8, excellent 0; rule 3 is ((good OR excellent) AND good) with PROD/ASUM
    assert r.strengths == pytest.approx([0.2, 0.4, 0.64])
    # MAX per singleton: low max(0.2, 0.4), mid 0.4, high 0.64 at 20 + service
    want = (0.4 * 5 + 0.4 * 15 + 0.64 * 24) / (0.4 + 0.4 + 0.64)
    assert r.outputs["tip"] == pytest.approx(want)
    assert e.evaluate_batch({"service": [4.0]})["tip"][0] == pytest.approx(want)
    assert (
        e.rules[2].text
        == "IF (service IS good OR service IS excellent) AND service IS good THEN tip IS high"
    )
    assert any("left to right" in n for n in e.notes)


def test_jfuzzylogic_terms_dsigm_cosine_and_a_collapsed_triangle():
    v = fkbs.load(TIPS, block="tip_singletons").input("service")
    x = np.array([1.0, 3.0, 4.5, 5.0, 6.0, 7.0])
    s1, s2 = 1 / (1 + np.exp(-2 * (x - 3))), 1 / (1 + np.exp(-2 * (x - 6)))
    np.testing.assert_allclose(v.term("edge").membership(x), np.maximum(s1 - s2, 0), atol=1e-12)
    # COSINE 2 5: (1 + cos(pi (x - 5) / 2)) / 2 within 2 of 5
    np.testing.assert_allclose(
        v.term("hump").membership(x), [0, 0, (1 + math.cos(math.pi / 4)) / 2, 1, 0.5, 0]
    )
    assert v.term("never").membership(np.array([0.0, 0.1])).tolist() == [1.0, 0.0]


def test_jfuzzylogic_slips_its_parser_mends_are_mended_and_said():
    text = TIPS.read_text().replace("DEFAULT := 10;", "DEFAULT = 10\n")
    e = fkbs.loads_fcl(text, block="tip_singletons")
    assert e.output("tip").default == 10.0
    assert any("'=' read as ':='" in n for n in e.notes)
    assert any("';' missing" in n for n in e.notes)


def _where(text, word):
    """1-based line and column of `word` in `text`."""
    for n, line in enumerate(text.splitlines(), start=1):
        if word in line:
            return n, line.index(word) + 1
    raise AssertionError(word)


def test_a_real_mistake_in_a_jfuzzylogic_rule_keeps_its_line_and_column():
    text = TIPS.read_text().replace("THEN tip IS generous", "THEN tip IS generus")
    with pytest.raises(RuleSyntaxError) as err:
        fkbs.loads_fcl(text, block="tip_mamdani")
    assert (err.value.line, err.value.column) == _where(text, "generus")
    assert err.value.valid[0] == "generous"


# -------------------------------------------------------------------------------- fuzzylite
def _dimmer_by_hand(ambient, motion):
    """dimmer.fll evaluated from fuzzylite's definitions, without fkbs."""
    dark = min(1.0, max(0.0, (0.5 - ambient) / 0.5))
    bright = min(1.0, max(0.0, (ambient - 0.5) / 0.5))
    medium = (
        0.5 * (1 + math.cos(2 * math.pi / 0.5 * (ambient - 0.5)))
        if abs(ambient - 0.5) <= 0.25
        else 0.0
    )
    moving = 1 / (1 + math.exp(-2 * (motion - 5)))
    w1, w2, w3 = dark, min(medium, moving), bright
    x = (np.arange(200) + 0.5) / 200  # Centroid 200: the midpoints of 200 intervals
    y = np.maximum.reduce(
        [
            np.minimum(w1, _tri(x, 0.5, 0.75, 1.0)),
            np.minimum(w2**2, _tri(x, 0.25, 0.5, 0.75)),  # very medium
            np.minimum(w3, _tri(x, 0.0, 0.25, 0.5)),
        ]
    )
    power = _centroid(x, y) if y.sum() else math.nan
    # rule 4 reads power.high and power.medium as rules 1 and 2 left them
    w4 = max(w1, w2**2)
    inverse = (w4 * 0.25 + 0.5 * (1 - power)) / (w4 + 0.5)
    # Tsukamoto: up reaches very(w2) at very(w2); down reaches w3 at 1 - w3
    up, down = w2**2, w3
    ramped = (up * up + down * (1 - down)) / (up + down) if up + down else math.nan
    return {"power": power, "inverse": inverse, "ramped": ramped}


@pytest.mark.parametrize("path", [DIMMER_FLL, DIMMER_FCL], ids=["fll", "fcl"])
@pytest.mark.parametrize(("ambient", "motion"), [(0.1, 7.0), (0.45, 7.0), (0.62, 4.0), (0.7, 9.0)])
def test_fuzzylite_files_mean_what_fuzzylite_computes(path, ambient, motion):
    # FLL keeps the resolution of Centroid 200; fuzzylite's FCL has no place for it
    e = fkbs.load(path).with_resolution(
        None if path == DIMMER_FLL else 200, discretisation="fuzzylite"
    )
    got = e.evaluate({"ambient": ambient, "motion": motion}).outputs
    want = _dimmer_by_hand(ambient, motion)
    for name, value in want.items():
        if math.isnan(value):
            assert math.isnan(got[name])
        else:
            assert got[name] == pytest.approx(value, abs=1e-12), name


def test_fuzzylites_fcl_is_told_and_read_in_fuzzylites_parameter_order():
    text = DIMMER_FCL.read_text()
    assert detect_fcl(text)[0] == "fuzzylite"
    e = fkbs.load(DIMMER_FCL)
    bell, sigmoid = e.input("motion").term("still"), e.input("motion").term("moving")
    assert bell.params == (2.0, 3.0, 0.0)  # Bell center width slope -> a b c
    assert sigmoid.params == (2.0, 5.0)  # Sigmoid inflection slope -> a c
    assert e.output("inverse").lock_previous and e.output("ramped").tsukamoto
    # read as IEC FCL, Bell takes MATLAB's order (a b c), and a width of 0 makes no bell
    with pytest.raises(FileFormatError, match="line 25: term 'still' .*width"):
        fkbs.load(DIMMER_FCL, dialect="iec")


def test_the_fll_resolution_is_kept_and_used_only_under_a_discretisation():
    e = fkbs.load(DIMMER_FLL)
    assert e.output("power").resolution == 200
    exact = e.evaluate({"ambient": 0.45, "motion": 7}).outputs["power"]
    coarse = e.with_resolution(None, discretisation="fuzzylite").evaluate(
        {"ambient": 0.45, "motion": 7}
    )
    assert exact != coarse.outputs["power"]
    assert exact == pytest.approx(coarse.outputs["power"], abs=1e-3)


def test_a_locked_output_keeps_its_last_value_through_a_batch():
    text = DIMMER_FLL.read_text()
    text = text.replace("if power is high or power is medium then", "if power is high then")
    text = text.replace(
        "if motion is any then inverse is high", "if ambient is dark then inverse is high"
    )
    e = fkbs.loads_fll(text)
    # from ambient 0.5 up, no rule concludes inverse: it keeps the value of the row before
    b = e.evaluate_batch({"ambient": [0.2, 0.7, 0.9, 0.3], "motion": [5, 5, 5, 5]})
    assert b.defaulted["inverse"].tolist() == [False, True, True, False]
    assert b["inverse"][1] == b["inverse"][2] == b["inverse"][0]
    assert b["inverse"][3] != b["inverse"][0]
    assert math.isnan(e.evaluate({"ambient": 0.7, "motion": 5}).outputs["inverse"])


def test_fuzzylites_fis_keeps_its_hedges_terms_and_names():
    e = fkbs.load(COMFORT)
    assert e.dialect == "fuzzylite"
    assert [v.name for v in e.inputs] == ["roomtemp", "humidity", "hour"]
    assert e.input("hour").terms == []
    assert [r.text for r in e.rules] == [
        "IF roomtemp IS very warm THEN fan IS fast, setpoint IS by_hour",
        "IF NOT (roomtemp IS cold) AND humidity IS not somewhat dry THEN fan IS slow",
        "IF roomtemp IS any THEN setpoint IS by_hour WITH 0.5",
    ]
    r = e.evaluate({"roomtemp": 25, "humidity": 0.3, "hour": 8})
    # warm = 10/15 -> very warm 4/9; both rules conclude the linear setpoint 0.25 * 8 + 18
    assert r.outputs["setpoint"] == 20.0
    cold, dry = 0.0, 0.5
    slow = min(1 - cold, 1 - math.sqrt(dry))
    fast = (10 / 15) ** 2
    x = np.linspace(0, 1, 400001)
    y = np.maximum(
        np.minimum(slow, _tri(x, -1e-12, 0, 0.6)), np.minimum(fast, np.interp(x, [0.4, 1], [0, 1]))
    )
    assert r.outputs["fan"] == pytest.approx(_centroid(x, y), abs=1e-6)


# ------------------------------------------------------------------------------ round trips
def _same(a, b):
    rng = np.random.default_rng(3)
    rows = {v.name: rng.uniform(v.minimum, v.maximum, 300) for v in a.inputs}
    ra, rb = a.evaluate_batch(rows), b.evaluate_batch(rows)
    for name in ra:
        np.testing.assert_allclose(ra[name], rb[name], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("path", "dialect"),
    [(TIPS, "jfuzzylogic"), (DIMMER_FCL, "fuzzylite"), (TIPS, "iec"), (DIMMER_FCL, "iec")],
)
def test_an_fcl_file_exported_and_read_back_in_a_dialect_evaluates_the_same(path, dialect):
    for engine in fkbs.load_all(path).values():
        text = fkbs.dumps_fcl(engine, dialect)
        back = fkbs.loads_fcl(text, dialect=dialect)
        _same(engine, back)
        assert fkbs.dumps_fcl(back, dialect) == text


def test_all_blocks_export_together():
    engines = fkbs.load_all(TIPS)
    text = fkbs.dumps_fcl_all(engines.values(), "jfuzzylogic")
    back = fkbs.loads_fcl_all(text, dialect="jfuzzylogic")
    assert list(back) == list(engines)
    for name in engines:
        _same(engines[name], back[name])


@pytest.mark.parametrize("path", [DIMMER_FLL, DIMMER_FCL, COMFORT])
def test_fuzzylite_systems_go_through_fll_and_fuzzylites_fis_unchanged(path):
    e = fkbs.load(path)
    text = fkbs.dumps_fll(e)
    _same(e, fkbs.loads_fll(text))
    assert fkbs.dumps_fll(fkbs.loads_fll(text)) == text
    if path == COMFORT:
        _same(e, fkbs.loads_fis(fkbs.dumps_fis(e, "fuzzylite")))


def test_what_a_dialect_cannot_say_is_refused_by_name():
    dimmer = fkbs.load(DIMMER_FLL)
    with pytest.raises(ExportError, match="jFuzzyLogic"):
        fkbs.dumps_fcl(dimmer, "jfuzzylogic")
    tips = fkbs.load(TIPS, block="tip_singletons")
    with pytest.raises(ExportError, match="fuzzylite"):
        fkbs.dumps_fll(tips)  # its DSIGM keeps only the positive part
    comfort = fkbs.load(COMFORT)
    with pytest.raises(ExportError, match="cannot mix Mamdani and Sugeno"):
        fkbs.dumps_fis(comfort)  # only fuzzylite's .fis has hybrid systems
    x = fkbs.InputVariable("x", 0, 1, [fkbs.Triangle("lo", 0, 0, 1)])
    y = fkbs.OutputVariable("y", 0, 1, [fkbs.Triangle("on", 0, 1, 1)])
    hedged = fkbs.Engine([x], [y], ["IF x IS very lo THEN y IS on"])
    with pytest.raises(ExportError, match="hedges"):
        fkbs.dumps_fis(hedged)  # nor has MATLAB's any hedges
    assert "1.2, 1 (1) : 1" in fkbs.dumps_fis(hedged, "fuzzylite")  # fuzzylite codes very as .2


def test_fll_errors_name_the_line_and_column():
    text = DIMMER_FLL.read_text()
    with pytest.raises(FileFormatError, match="line 11: unknown term 'Ramps'"):
        fkbs.loads_fll(text.replace("bright Ramp", "bright Ramps"))
    bad = text.replace("then power is high", "then power is hihg")
    with pytest.raises(RuleSyntaxError) as err:
        fkbs.loads_fll(bad)
    assert (err.value.line, err.value.column) == _where(bad, "hihg")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from([TIPS, DIMMER_FLL, DIMMER_FCL, COMFORT]),
    st.integers(0, 4000),
    st.integers(0, 30),
    st.text(alphabet="()*/;:=.,-+ \nabXY01|#%^~!'[]", max_size=6),
)
def test_a_damaged_file_in_any_dialect_is_a_rule_base_or_a_rule_base_error(path, at, cut, junk):
    text = path.read_text()
    at = at % len(text)
    damaged = text[:at] + junk + text[at + cut :]
    try:
        if path.suffix == ".fcl":
            fkbs.loads_fcl_all(damaged)
        elif path.suffix == ".fll":
            fkbs.loads_fll(damaged)
        else:
            fkbs.loads_fis(damaged)
    except fkbs.FKBSError as error:
        assert str(error)
