"""Command line of ``scripts/results.sh`` (see its ``--help``)."""

import argparse
import os
import sys
import tempfile

from .provenance import ROOT
from .stages import BY_NAME, STAGES

DESCRIPTION = """\
Write every committed result, then render the pages from them.

Each stage answers one question and writes <out>/<stage>.json with a provenance block
(commit, date, command, machine and its loop time). Full mode writes docs/results/ (the
committed results; hours on two cores); --quick runs every stage short into a scratch
folder (printed) and never into docs/results/. A stage that needs root is skipped with a
message without it. --render writes
docs/RESULTS.md and README.md's results table from the files; --render --check only
compares and exits 1 if the pages differ from what the files give."""


def parse(argv):
    parser = argparse.ArgumentParser(prog='scripts/results.sh', description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--list', action='store_true', help='list the stages and exit')
    parser.add_argument('--only', nargs='+', metavar='NAME', help='run only these stages')
    parser.add_argument('--quick', action='store_true',
                        help='short runs into a scratch folder (never docs/results)')
    parser.add_argument('--out', help='results folder (default: docs/results, or a new scratch '
                                      'folder with --quick)')
    parser.add_argument('--render', action='store_true',
                        help='render docs/RESULTS.md and README.md from the results folder '
                             '(no stage runs unless --only is given)')
    parser.add_argument('--check', action='store_true',
                        help='with --render: compare instead of writing; exit 1 on a difference')
    parser.add_argument('--pages', default=ROOT, help=argparse.SUPPRESS)
    return parser, parser.parse_args(argv)


def list_stages():
    for stage in STAGES:
        root = ' (needs root)' if stage.needs_root else ''
        print(f'{stage.name:<20} {stage.group:<12} {stage.summary}{root}')


def main(argv=None):
    parser, args = parse(argv)
    if args.list:
        list_stages()
        return 0
    if args.check and not args.render:
        parser.error('--check goes with --render')
    unknown = [name for name in args.only or () if name not in BY_NAME]
    if unknown:
        print(f"results: unknown stage {', '.join(repr(n) for n in unknown)}; "
              f"valid stages: {' '.join(BY_NAME)}", file=sys.stderr)
        return 2
    committed = os.path.join(ROOT, 'docs', 'results')
    out = os.path.abspath(args.out) if args.out else None
    if args.quick:
        if out is None:
            out = tempfile.mkdtemp(prefix='results-quick.')
        if os.path.realpath(out) == os.path.realpath(committed):
            print('results: --quick never writes docs/results (give another --out)',
                  file=sys.stderr)
            return 2
    out = out or committed
    failed = []
    if not args.render or args.only:
        from .run import run_stages
        stages = [BY_NAME[n] for n in args.only] if args.only else list(STAGES)
        work = (os.path.join(out, '.work') if args.quick
                else os.path.join(ROOT, 'runs', 'results'))
        print(f'[results] writing to {out}')
        failed = run_stages(stages, args.quick, out, work)
    if args.render:
        from .render import render_pages
        status = render_pages(out, args.pages, check=args.check)
        if status:
            return status
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
