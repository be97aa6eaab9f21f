#!/usr/bin/env python3
"""Every member of an options struct that lists its fields for JSON (core/json_fields.h) is in
that list, so that report.json holds every option and `semap map --options` repeats a run: a
member added to the struct but not to `fields` fails here. A member that is deliberately not
an option says "not saved" on its line. Every struct named ...Options lists its fields, or
says on its first line why it is not JSON ("struct XOptions {  // not JSON: wiring"). Then
shows it can fail: a struct with an unlisted member, and an Options struct with neither, must
be reported.

Usage: options_fields_test.py REPO_ROOT
"""
import pathlib
import re
import sys

STRUCT = re.compile(r'^struct (\w+) \{([^\n]*)\n(.*?)^\};', re.M | re.S)
MEMBER = re.compile(r'^  (?!//|static |void |nlohmann|[A-Z]\w* \w+\(|\w+\()'
                    r'[A-Za-z_:][\w:<>, ]*?[\w>*]\s+(\w+)\s*(?:=[^;]*)?;(.*)$')


def unlisted(text):
    """(struct, member) for every member missing from its struct's field list."""
    missing = []
    for struct in STRUCT.finditer(text):
        body = struct.group(3)
        if 'static void fields(' not in body:
            if struct.group(1).endswith('Options') and 'not JSON:' not in struct.group(2):
                missing.append((struct.group(1), '(no fields() and no "not JSON:" reason)'))
            continue
        listed = set(re.findall(r'visit\("\w+", self\.(\w+)', body))
        for line in body.split('\n'):
            member = MEMBER.match(line)
            if member and 'not saved' not in member.group(2) and member.group(1) not in listed:
                missing.append((struct.group(1), member.group(1)))
    return missing


def main(root):
    failures = []
    checked = 0
    for path in sorted(pathlib.Path(root, 'server').rglob('*.h')):
        text = path.read_text()
        checked += text.count('static void fields(')
        failures += [f'{path.relative_to(root)}: {s} {m}' if m.startswith('(') else
                     f'{path.relative_to(root)}: {s}::{m} is not in its fields()'
                     for s, m in unlisted(text)]
    sample = ('struct Demo {\n  int kept = 1;\n  float forgotten = 2.0f;  // the bug\n'
              '  const int* signal = nullptr;  // not saved: a pointer\n'
              '  template <class Self, class Visit>\n  static void fields(Self& self, Visit&& visit) {\n'
              '    visit("kept", self.kept);\n  }\n};\n')
    if unlisted(sample) != [('Demo', 'forgotten')]:
        failures.append(f'the check misses an unlisted member: {unlisted(sample)}')
    silent = 'struct DemoOptions {\n  int radius = 1;\n};\nstruct WiringOptions {  // not JSON: pointers\n  int* p;\n};\n'
    if [s for s, _ in unlisted(silent)] != ['DemoOptions']:
        failures.append(f'the check misses an Options struct without fields: {unlisted(silent)}')
    if checked < 10:
        failures.append(f'only {checked} structs list their fields: the scan is broken')
    for f in failures:
        print('FAIL:', f)
    print(f'{checked} options structs checked')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
