"""Render docs/RESULTS.md and README.md's results table from the files in docs/results/.

The pages are never edited by hand: every figure on them comes from a result file through a
section of :mod:`results_tool.sections`, and ``--render --check`` fails when the committed
pages differ from what the committed files give.
"""

import difflib
import json
import os
import re
import sys

from . import provenance
from .run import shown_path
from .sections import SECTIONS, Missing

RESULTS_PAGE = os.path.join('docs', 'RESULTS.md')
README = 'README.md'
BEGIN = '<!-- results:begin (rendered by scripts/results.sh --render; do not edit) -->'
END = '<!-- results:end -->'
GROUPS = (('offline', 'Offline studies'), ('ros', 'ROS experiments'),
          ('reliability', 'Reliability'), ('bench', 'Benchmarks'))

INTRO = """\
# Results

Rendered by `scripts/results.sh --render` from the files in [results/](results/); do not edit
by hand. Every figure on this page comes from one of those files, and every file from one
stage of `scripts/results.sh` (`scripts/results.sh --list`), whose command and provenance
(commit, date, the machine's CPUs and the time of one fixed loop, `scripts/bench/cpu_speed.py`,
before and after the stage) each section gives. Rerun a stage with
`scripts/results.sh --only NAME`, then `scripts/results.sh --render`.

This shared machine's speed moves 2-4x within an hour: compare a timing with the loop time
beside it, and ratios only within one run. A verdict says **met** or **missed** against a
target the project set itself (the issue that set it is named), **supported** or **not
supported** for a claim of the paper, and **not measured** where the stage has not run.
"""


def anchor(title):
    """GitHub's anchor of a heading."""
    slug = re.sub(r'[^\w\- ]', '', title.strip().lower())
    return slug.replace(' ', '-')


def load(folder, name):
    """A result file and its checked provenance, or None when the file does not exist."""
    path = os.path.join(folder, f'{name}.json')
    if not os.path.exists(path):
        return None
    shown = shown_path(path)
    with open(path, encoding='utf-8') as stream:
        try:
            data = json.load(stream)
        except json.JSONDecodeError as error:
            raise provenance.ProvenanceError(f'{shown}: not JSON ({error})') from None
    provenance.check(data, shown)
    return data


def provenance_line(block):
    """One line saying which code wrote a file, when, where and how fast the machine was."""
    loop = block['machine']['cpu_loop_ms']
    dirty = ' (with uncommitted changes)' if block['dirty'] else ''
    quick = ' **quick mode**' if block['quick'] else ''
    return (f"Written{quick} by commit `{block['commit'][:10]}`{dirty} on "
            f"{block['date'][:10]} in {block.get('elapsed_s', 0):.0f} s, "
            f"{block['machine']['cpus']} CPUs, the machine's loop {loop['before']:g} ms before "
            f"and {loop['after']:g} ms after.")


def section_lines(section, data, name):
    """The section's heading, question, method, command, provenance, body and verdicts."""
    lines = [f'### {section.title}', '', f'**Question.** {section.question}', '',
             f'**Method.** {section.method}', '']
    if data is None:
        lines += [f'**Not measured yet**: `scripts/results.sh --only {name}` writes '
                  f'[results/{name}.json](results/{name}.json).', '']
        return lines, [c.missing() for c in section.claims_if_missing]
    block = data['provenance']
    commands = '; '.join(f'`{c}`' for c in block['commands'])
    lines += [f"**Command.** `{block['regenerate']}`, which runs {commands}. "
              f'{provenance_line(block)} Data: [results/{name}.json](results/{name}.json).', '']
    try:
        body, claims = section.render(data)
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise Missing(f'docs/results/{name}.json: {section.title}: cannot read {error!r}') \
            from None
    failed = [key for key, value in data.items() if key == 'exit_code' or
              isinstance(value, dict) and 'exit_code' in value]
    if failed:
        lines += ['**Its command exited non-zero** (it wrote its result, which the verdict '
                  'reads; the stage log in its work folder says why).', '']
    lines += body
    if claims:
        lines += ['**Verdict.** ' + ' '.join(c.sentence() for c in claims), '']
    return lines, claims


def _totals(blocks):
    """One paragraph: how many stages have a file, their commits, dates and total time."""
    if not blocks:
        return 'No stage has written its file yet.\n'
    commits = sorted({b['commit'][:10] for b in blocks})
    dates = sorted(b['date'][:10] for b in blocks)
    minutes = sum(b.get('elapsed_s', 0) for b in blocks) / 60
    when = dates[0] if dates[0] == dates[-1] else f'{dates[0]} to {dates[-1]}'
    return (f"{len(blocks)} of {len(SECTIONS)} stages have their file, written by commit"
            f"{'s' if len(commits) > 1 else ''} {', '.join(f'`{c}`' for c in commits)} on "
            f'{when}; their stages took {minutes:.0f} min in all.\n')


def render(folder):
    """(RESULTS.md text, README table lines) from the result files in ``folder``."""
    sections_by_group, claims, found_blocks = {}, [], []
    for section in SECTIONS:
        data = load(folder, section.name)
        if data is not None:
            found_blocks.append(data['provenance'])
        lines, found = section_lines(section, data, section.name)
        for claim in found:
            claim.link = anchor(section.title)
            claim.file = section.name
        claims += found
        sections_by_group.setdefault(section.group, []).extend(lines)
    page = [INTRO, _totals(found_blocks), '## Claims and targets', '',
            '| claim or target | verdict | now | file |', '|---|---|---|---|']
    for claim in claims:
        page.append(f'| {claim.text} | {claim.verdict_cell()} | {claim.figure} | '
                    f'[{claim.file}](#{claim.link}) |')
    page.append('')
    for group, heading in GROUPS:
        page += [f'## {heading}', ''] + sections_by_group.get(group, [])
    glance = ['| what | now | verdict |', '|---|---|---|']
    for claim in claims:
        if claim.glance:
            glance.append(f'| {claim.glance} | {claim.figure} | '
                          f'[{claim.verdict}](docs/RESULTS.md#{claim.link}) |')
    return '\n'.join(page).rstrip('\n') + '\n', glance


def readme_with(readme, table):
    """README.md's text with the rendered table between its markers."""
    if BEGIN not in readme or END not in readme:
        raise Missing(f'{README}: the markers {BEGIN!r} and {END!r} are missing')
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + '\n' + '\n'.join(table) + '\n' + END + tail


def _compare(path, wanted):
    with open(path, encoding='utf-8') as stream:
        current = stream.read()
    if current == wanted:
        return True
    diff = difflib.unified_diff(current.splitlines(), wanted.splitlines(), path, 'rendered',
                                lineterm='', n=1)
    print('\n'.join(list(diff)[:40]), file=sys.stderr)
    return False


def render_pages(folder, pages_root, check=False):
    """Write (or with ``check`` compare) the pages; returns the exit status."""
    try:
        page, table = render(folder)
        readme_path = os.path.join(pages_root, README)
        with open(readme_path, encoding='utf-8') as stream:
            readme = readme_with(stream.read(), table)
    except (provenance.ProvenanceError, Missing) as error:
        print(f'results: {error}', file=sys.stderr)
        return 2
    results_path = os.path.join(pages_root, RESULTS_PAGE)
    if check:
        same = [_compare(results_path, page), _compare(readme_path, readme)]
        if not all(same):
            print('results: the pages differ from what the result files give; run '
                  '`scripts/results.sh --render`', file=sys.stderr)
            return 1
        print('[results] the pages match the result files')
        return 0
    for path, text in ((results_path, page), (readme_path, readme)):
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(text)
    print(f'[results] rendered {shown_path(results_path)} and the table of '
          f'{shown_path(readme_path)}')
    return 0
