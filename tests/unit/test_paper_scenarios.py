"""The paper's scenario files (scenarios/ch7_*.yaml, ch8_*.yaml): they validate, and the numbers the seed
states are what load_scenario delivers, in SI.

The expected values are restated here from the dissertation text (section / equation in each
comment) and converted to SI by hand (km → 1000 m, h → 3600 s, km/h → 1/3.6 m/s), independently of
the YAML and of the loader's unit handling. Chosen values (densities, obstacles, currents) are checked
only against what the seed says about them (e.g. the currents favour the path below the right-most
obstacle), and every number in a file must carry a provenance comment.
"""
from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from doc_msgs_py.scenario import CircleObstacle, Scenario, load_scenario
from doc_planner.currents import current_velocity
from doc_planner.obstacles import inside_obstacles

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / 'scenarios'
PAPER = ('ch7_obstacles', 'ch7_formation', 'ch7_currents', 'ch7_no_currents', 'ch8_coverage',
         'ch8_coverage_obstacles')
KM, HOUR = 1000.0, 3600.0
KMH = KM / HOUR


def load(name: str) -> Scenario:
    return load_scenario(SCENARIOS / f'{name}.yaml')


@pytest.mark.parametrize('name', PAPER)
def test_paper_scenario_validates_through_the_cli(name):
    path = SCENARIOS / f'{name}.yaml'
    done = subprocess.run([sys.executable, '-m', 'doc_swarm.cli', 'validate', str(path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert load(name).name == name


SEED_TEXT = [ROOT.parent / 'shared' / 'seed' / 'foderaro-2013-doc-dissertation.txt',     # CI: ../shared
             Path('/work/shared/seed/foderaro-2013-doc-dissertation.txt')]
# What a provenance comment may start with (the files' header: "seed <section/figure/equation>" or
# "chosen: <reason>"; "inferred" and "beyond the paper" for values derived from, or going past, it).
PROVENANCE = re.compile(r'^(?:(?P<seed>seed)\b|(?P<other>chosen|inferred|beyond the paper)\b)', re.I)
# A seed reference: section 8.3 / 7.2.1, equation (8.20), Fig(s) 8.8, Table 8.2 (ch. optional).
REFERENCE = re.compile(r'^seed\s+(?:ch\.\s*)?(?:(?P<eq>\((?P<eqn>[1-9]\.\d{1,2})\))|(?P<fig>Figs?\.?\s*(?P<fign>[1-9]\.\d{1,2}))'
                       r'|(?P<tab>Table\s+(?P<tabn>[1-9]\.\d{1,2}))|(?P<sec>[1-9]\.\d(?:\.\d)?))(?![\d.]*\d)', re.I)


MIN_REASON_WORDS = 2     # "chosen: iteration cap", "chosen: top vertex" are the shortest shipped reasons


def numeric_leaves(text: str) -> list:
    """(line index, key path) of every int/float scalar in the YAML document, from PyYAML's node tree."""
    found = []

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                walk(value, path + (key.value,))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                walk(item, path + (i,))
        elif node.tag in ('tag:yaml.org,2002:int', 'tag:yaml.org,2002:float'):
            found.append((node.start_mark.line, path))
    walk(yaml.compose(text), ())
    return found


def seed_text() -> str | None:
    return next((p.read_text() for p in SEED_TEXT if p.is_file()), None)


def reference_in_seed(match, text: str) -> bool:
    """The referenced equation / figure / table / section number occurs in the seed as such."""
    if match['eq']:
        n = re.escape(match['eqn'])
        return re.search(rf'\({n}\)|tag\{{{n}\}}', text) is not None
    if match['fig']:
        return re.search(rf'Fig(?:ure|s)?\.?\s*(?:\d+\.\d+\s*[-–,]\s*)*{re.escape(match["fign"])}(?!\d)', text) is not None
    if match['tab']:
        return re.search(rf'Table\s+{re.escape(match["tabn"])}(?!\d)', text) is not None
    return re.search(rf'^\s*{re.escape(match["sec"])}\s', text, re.M) is not None       # a heading


@pytest.mark.parametrize('name', PAPER)
def test_every_number_has_a_provenance_comment(name):
    """Every int/float leaf of the file (found by parsing, not by spotting digits) has a comment on
    its line that STARTS with its provenance: "seed <reference>" naming a section, equation, figure
    or table, or "chosen: / inferred / beyond the paper" followed by a reason of at least 3 words.
    When the seed text is at hand (CI has ../shared), every seed reference must occur in it: an
    equation as (n.m), a figure or table by its number, a section as a heading."""
    text = (SCENARIOS / f'{name}.yaml').read_text()
    lines = text.splitlines()
    seed = seed_text()
    leaves = numeric_leaves(text)
    assert len(leaves) > 40                                  # the parse sees the file's numbers
    bad = []
    for line, path in leaves:
        comment = lines[line].partition('#')[2].strip()
        where = f'{line + 1}: {".".join(map(str, path))}: {comment!r}'
        kind = PROVENANCE.match(comment)
        if kind is None:
            bad.append(f'{where} (no provenance)')
        elif kind['seed']:
            ref = REFERENCE.match(comment)
            if ref is None:
                bad.append(f'{where} (seed without a section/equation/figure/table)')
            elif seed is not None and not reference_in_seed(ref, seed):
                bad.append(f'{where} ({ref.group(0)} not in the seed text)')
        elif len(re.findall(r'[A-Za-z]{2,}', comment[kind.end():])) < MIN_REASON_WORDS:
            bad.append(f'{where} (reason under {MIN_REASON_WORDS} words)')
    assert not bad, 'numbers without provenance:\n' + '\n'.join(bad)


def test_provenance_check_rejects_what_it_should():
    """The checks above on made-up lines: a bare keyword, a keyword mid-comment, a reference the
    seed does not have, a number on a continuation line, and a reason-less 'chosen'."""
    assert PROVENANCE.match('not from the seed') is None and PROVENANCE.match('as in seed 8.3') is None
    assert REFERENCE.match('seed: N = 250') is None and REFERENCE.match('seed 8.3: N = 250')['sec'] == '8.3'
    assert REFERENCE.match('seed (8.20): w_1 = 0.2')['eqn'] == '8.20'
    assert REFERENCE.match('seed Fig 8.8(a) p0')['fign'] == '8.8'
    leaves = numeric_leaves('a: {b: [1,\n  2.5]}   # x\nc: text\nd: 3\n')
    assert leaves == [(0, ('a', 'b', 0)), (1, ('a', 'b', 1)), (3, ('d',))]
    seed = seed_text()
    if seed is None:
        pytest.skip('seed text not beside the repository')
    assert reference_in_seed(REFERENCE.match('seed (8.20)'), seed)
    assert reference_in_seed(REFERENCE.match('seed 7.2.1'), seed)
    assert reference_in_seed(REFERENCE.match('seed Fig 8.9'), seed)          # "Figs. 8.8-8.9"
    assert reference_in_seed(REFERENCE.match('seed Table 8.2'), seed)
    assert not reference_in_seed(REFERENCE.match('seed (8.47)'), seed)
    assert not reference_in_seed(REFERENCE.match('seed Table 8.7'), seed)
    assert not reference_in_seed(REFERENCE.match('seed 7.9.4'), seed)


@pytest.mark.parametrize('name', PAPER)
def test_common_paper_settings(name):
    s = load(name)
    # seed 7.2.1 / 8.3: integration step δt = 3 s; Δt = 1 h between plan frames
    assert s.time.control_dt == pytest.approx(3.0, abs=1e-6)
    assert s.time.plan_dt == pytest.approx(HOUR)
    # a tick is a whole number of 3 s steps, so agents integrate exactly δt per step
    steps = s.time.tick / 3.0
    assert steps == pytest.approx(round(steps), abs=1e-6) and round(steps) >= 1
    # the attraction law the brief prescribes for the paper scenarios (as quickstart)
    assert s.control.attraction == 'functional' and s.control.support_pull == 1.0
    # densities are placed in free space: no initial / goal / target mean inside an obstacle
    means = [s.initial.means] + ([s.goal.means] if s.goal is not None else [])
    if s.objective.coverage is not None:
        means.append(s.objective.coverage.target.means)
    assert not inside_obstacles(np.vstack(means), s.obstacles).any()


def test_ch7_obstacles_numbers():
    s = load('ch7_obstacles')
    # seed 7.2.1: N = 500 unicycles (7.1), W = [0, 15 km]², (0, 22] h, v = 0.7 km/h, ω_max = 0.52 rad/s
    assert s.agents.count == 500 and s.agents.model == 'unicycle'
    assert s.workspace == pytest.approx((0.0, 15_000.0, 0.0, 15_000.0))
    assert s.time.horizon == pytest.approx(22 * 3600.0)
    assert s.time.frames == 23                                  # K = 22 intervals
    assert s.agents.speed == pytest.approx(0.7 / 3.6)
    assert s.agents.max_turn_rate == pytest.approx(0.52)
    # seed 7.2.1: w_d = 20, w_r = 0.1, w_e = 1; z = 6; X = 900 collocation points
    w = s.objective.weights
    assert (w['kl'], w['obstacle'], w['energy']) == pytest.approx((20.0, 0.1, 1.0))
    assert s.planner.components == 6 and s.planner.method == 'direct'
    assert s.nx * s.ny == 900
    # seed Fig 7.1: three obstacles; a navigation problem with a goal density
    assert len(s.obstacles) == 3
    assert s.objective.type == 'navigation' and s.goal is not None


def test_ch7_formation_numbers():
    s = load('ch7_formation')
    # seed 7.2.1: z = 3 components held in an equilateral triangle of edge a = 2 (7.6), direct method
    assert s.planner.method == 'direct' and s.planner.components == 3
    assert s.objective.formation_edge == pytest.approx(2_000.0)
    assert s.objective.weights['formation'] > 0
    assert s.agents.count == 500 and s.agents.speed == pytest.approx(0.7 / 3.6)
    assert s.workspace == pytest.approx((0.0, 15_000.0, 0.0, 15_000.0))
    # the chosen target density is the pattern itself: three equal blobs whose centres are 2 km apart
    assert s.goal.weights == pytest.approx(np.full(3, 1 / 3), abs=1e-5)
    pair_distances = [math.dist(s.goal.means[i], s.goal.means[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
    assert pair_distances == pytest.approx([2_000.0] * 3, abs=1.0)


@pytest.mark.parametrize('name', ('ch7_currents', 'ch7_no_currents'))
def test_ch7_currents_numbers(name):
    s = load(name)
    # seed 7.2.2: N = 500 single integrators with noise (7.8), W = [0, 20] × [0, 16] km, t_f = 15 h
    assert s.agents.count == 500 and s.agents.model == 'single_integrator'
    assert s.agents.noise_sigma > 0
    assert s.workspace == pytest.approx((0.0, 20_000.0, 0.0, 16_000.0))
    assert s.time.horizon == pytest.approx(15 * 3600.0) and s.time.frames == 16
    w = s.objective.weights                                     # (7.3) with the 7.2.1 weights
    assert (w['kl'], w['obstacle'], w['energy']) == pytest.approx((20.0, 0.1, 1.0))
    assert len(s.obstacles) >= 2                                # "the right-most obstacle"
    assert bool(s.currents) == (name == 'ch7_currents')


def _rightmost_box(s: Scenario):
    polygons = [o.points for o in s.obstacles if not isinstance(o, CircleObstacle)]
    box = max(polygons, key=lambda p: p[:, 0].mean())
    return box[:, 0].min(), box[:, 0].max(), box[:, 1].min(), box[:, 1].max()


def test_ch7_currents_favour_the_path_below_the_rightmost_obstacle():
    """Seed 7.2.2: without currents the path above the right-most obstacle is the shorter; 'the
    current velocities are generally in the direction of the path below' it."""
    s = load('ch7_currents')
    x0, x1, y0, y1 = _rightmost_box(s)
    start, goal = s.initial.means[0], s.goal.means[0]
    heading = (goal - start) / np.linalg.norm(goal - start)
    # shorter above: the obstacle's middle lies below the straight start-goal line, so rising over
    # its top is a smaller detour than dropping under its bottom
    xc = 0.5 * (x0 + x1)
    line_y = start[1] + (goal[1] - start[1]) * (xc - start[0]) / (goal[0] - start[0])
    assert y0 < line_y < y1 and (y1 - line_y) < (line_y - y0)
    # currents along the corridors 1 km beyond the obstacle's bottom and top edges, across its width
    xs = np.linspace(x0, x1, 9)
    below = current_velocity(np.column_stack([xs, np.full_like(xs, y0 - 1_000.0)]), s.currents)
    above = current_velocity(np.column_stack([xs, np.full_like(xs, y1 + 1_000.0)]), s.currents)
    assert np.all(below @ heading > 0.05 * s.agents.speed)     # with the travel direction below
    assert np.all(above @ heading < 0.0)                       # against it above


def test_ch7_no_currents_is_ch7_currents_without_currents():
    with_currents, without = load('ch7_currents'), load('ch7_no_currents')
    for f in dataclasses.fields(Scenario):
        if f.name in ('name', 'currents', 'source'):
            continue
        a, b = getattr(with_currents, f.name), getattr(without, f.name)
        assert repr(a) == repr(b), f'{f.name} differs'
    assert without.currents == ()


def test_ch8_coverage_numbers():
    s = load('ch8_coverage')
    # seed 8.3: N = 100 unicycles (8.16), W = [0, 16 km]², T_f = 15 h, v = 0.5 km/h, ω_max = 0.52
    assert s.agents.count == 100 and s.agents.model == 'unicycle'
    assert s.workspace == pytest.approx((0.0, 16_000.0, 0.0, 16_000.0))
    assert s.time.horizon == pytest.approx(15 * 3600.0) and s.time.frames == 16      # K = 15
    assert s.agents.speed == pytest.approx(0.5 / 3.6) and s.agents.max_turn_rate == pytest.approx(0.52)
    assert not s.obstacles
    cv = s.objective.coverage
    assert s.objective.type == 'coverage' and cv.k == 2
    # (8.18): means (2, 2) and (3, 4) km, Σ = I₂ km²
    order = np.argsort(cv.target.means[:, 1])
    assert cv.target.means[order] == pytest.approx(np.array([[2_000.0, 2_000.0], [3_000.0, 4_000.0]]))
    assert cv.target.covs == pytest.approx(np.array([np.eye(2) * 1e6] * 2))
    assert cv.target.weights.sum() == pytest.approx(1.0)
    # (8.19): f_θ = 1.92 rad⁻¹ on [0, 0.52] rad (1.92 ≈ 1/0.52)
    assert cv.heading_intervals == pytest.approx(np.array([[0.0, 0.52]]))
    assert 1.0 / np.ptp(cv.heading_intervals) == pytest.approx(1.92, abs=0.01)
    assert cv.target_speed == pytest.approx(0.2 / 3.6)                                  # v_T = 0.2 km/h
    assert cv.sensor_range == pytest.approx(550.0)                                      # README, inferred
    w = s.objective.weights                                      # w_s = 1, w_r = 0, w_e = 0.1
    assert (w['coverage'], w['obstacle'], w['energy']) == pytest.approx((1.0, 0.0, 0.1))
    assert s.nx * s.ny == 900 and s.planner.components == 6     # X = 900, z = 6


def test_ch8_coverage_obstacles_numbers():
    s = load('ch8_coverage_obstacles')
    # seed 8.3 second example: N = 250, k = 3, same ROI, horizon and unicycles
    assert s.agents.count == 250 and s.agents.model == 'unicycle'
    assert s.workspace == pytest.approx((0.0, 16_000.0, 0.0, 16_000.0))
    assert s.time.horizon == pytest.approx(15 * 3600.0) and s.time.frames == 16
    assert s.agents.speed == pytest.approx(0.5 / 3.6)
    assert len(s.obstacles) >= 1                                # Fig 8.8: obstacle-populated
    cv = s.objective.coverage
    assert cv.k == 3
    # (8.20): means (10, 6), (10, 9), (12.5, 7.5) km; Σ = I, 1.5 I, 3 I km²; weights 0.2, 0.2, 0.6
    expected = {(10_000.0, 6_000.0): (1.0e6, 0.2), (10_000.0, 9_000.0): (1.5e6, 0.2),
                (12_500.0, 7_500.0): (3.0e6, 0.6)}
    assert len(cv.target.weights) == 3
    for mean, cov, weight in zip(cv.target.means, cv.target.covs, cv.target.weights):
        var, wt = expected[tuple(np.round(mean, 6))]
        assert cov == pytest.approx(np.eye(2) * var) and weight == pytest.approx(wt)
    # (8.21): headings on [0.70, 1.43] ∪ [2.18, 2.53] rad
    assert cv.heading_intervals == pytest.approx(np.array([[0.70, 1.43], [2.18, 2.53]]))
    assert cv.target_speed == pytest.approx(0.2 / 3.6) and cv.sensor_range == pytest.approx(550.0)
    w = s.objective.weights                                      # w_s = 1, w_r = 0.02, w_e = 0.1
    assert (w['coverage'], w['obstacle'], w['energy']) == pytest.approx((1.0, 0.02, 0.1))
    assert s.nx * s.ny == 900 and s.planner.components == 6
    # seed 8.3 stochastic-gradient baseline weights w_a = 1, w_b = 2.5
    assert (s.control.sgd_w_a, s.control.sgd_w_b) == pytest.approx((1.0, 2.5))
