"""`doc-swarm` — the DOC swarm command line (also `ros2 run doc_swarm doc-swarm`).

Subcommands: validate, generate, plan, run, score, compare, topics. Any subcommand given an invalid scenario
prints one line naming the key and exits 2 before anything starts.
"""
from __future__ import annotations

import argparse
import sys

from doc_msgs_py.scenario import ScenarioError

EXIT_INVALID_SCENARIO = 2


def _cmd_validate(args) -> int:
    from doc_msgs_py.scenario_files import load_named_scenario
    s = load_named_scenario(args.scenario)
    print(f'{s.name}: valid ({s.agents.count} agents, {s.nx}x{s.ny} grid, {s.time.frames} frames, '
          f'{len(s.obstacles)} obstacles, objective {s.objective.type})')
    return 0


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f'must be a non-negative integer, got {text}')
    return value


def _cmd_generate(args) -> int:
    from pathlib import Path
    from doc_msgs_py.scenario import parse_scenario
    from doc_swarm.generate import generate_scenario, scenario_yaml
    mapping = generate_scenario(args.kind, args.seed)
    s = parse_scenario(mapping)           # never write a file the loader would refuse
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(scenario_yaml(mapping, args.kind, args.seed))
    print(f'{out}: {s.name} ({s.agents.count} {s.agents.model} agents, {s.nx}x{s.ny} grid, '
          f'{len(s.obstacles)} obstacles, horizon {s.time.horizon / s.units.time:g} {s.units.time_name})')
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='doc-swarm', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p = sub.add_parser('validate', help='check a scenario file and exit (0 valid, 2 invalid)')
    p.add_argument('scenario')
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser('generate', help='write a random valid scenario (doc_swarm.generate distribution)')
    p.add_argument('--kind', choices=('navigation', 'coverage'), required=True)
    p.add_argument('--seed', type=_seed, required=True, help='non-negative; the same seed gives the same file')
    p.add_argument('--out', required=True, help='scenario file to write')
    p.set_defaults(func=_cmd_generate)
    from doc_swarm import compare_cli, inspect_topics, plan_cli, run_cli, score_cli
    compare_cli.add_parser(sub)
    plan_cli.add_parser(sub)
    run_cli.add_parser(sub)
    score_cli.add_parser(sub)
    inspect_topics.add_parser(sub)
    sub.choices['topics'].set_defaults(func=inspect_topics.run)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f'doc-swarm: invalid scenario: {exc}', file=sys.stderr)
        return EXIT_INVALID_SCENARIO
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
