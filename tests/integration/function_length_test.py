#!/usr/bin/env python3
"""No function in server/ is longer than 100 lines, except one whose comment says why: a
comment block right above it with "Long because". Counts the lines from a function's opening
brace to its closing one (namespace-level functions and out-of-class member functions;
lambdas count with the function that holds them). Then shows it can fail: a generated
151-line function must be reported, and the same with the reason must not.

Usage: function_length_test.py REPO_ROOT
"""
import pathlib
import re
import sys

LIMIT = 100
CONTAINER = re.compile(r'\b(namespace|class|struct|enum|union)\b[^;()]*\{\s*$')


def code_only(text):
    """The text with comments, strings and characters blanked; lines kept."""
    text = re.sub(r'/\*.*?\*/', lambda m: '\n' * m.group(0).count('\n'), text, flags=re.S)
    text = re.sub(r'//[^\n]*', '', text)
    text = re.sub(r'R"\((.*?)\)"', lambda m: '""' + '\n' * m.group(0).count('\n'), text,
                  flags=re.S)
    text = re.sub(r'"(?:\\.|[^"\\\n])*"', '""', text)
    return re.sub(r"'(?:\\.|[^'\\\n])+'", "''", text)


def long_functions(text):
    """(first line, lines) of every function body over LIMIT lines without a reason."""
    raw = text.split('\n')
    lines = code_only(text).split('\n')
    stack, found = [], []
    for number, line in enumerate(lines):
        for ch in line:
            if ch == '{':
                stack.append((number, bool(CONTAINER.search(line))))
            elif ch == '}' and stack:
                start, container = stack.pop()
                if container or not all(c for _, c in stack):
                    continue
                length = number - start + 1
                if length <= LIMIT or '(' not in ' '.join(lines[max(0, start - 4):start + 1]):
                    continue
                above = '\n'.join(raw[max(0, start - 12):start + 1])
                if 'Long because' not in above:
                    found.append((start + 1, length))
    return found


def main():
    root = pathlib.Path(sys.argv[1])
    failures = []
    files = sorted(p for p in (root / 'server').rglob('*') if p.suffix in ('.h', '.cpp'))
    for path in files:
        for line, length in long_functions(path.read_text()):
            failures.append(f'{path}:{line}: a function of {length} lines (over {LIMIT}) '
                            'without a "Long because" comment saying why')
    body = 'int f() {\n' + '  ++x;\n' * 149 + '}\n'
    if not long_functions(body):
        failures.append('the check missed a generated 151-line function')
    if long_functions('// Long because it must be.\n' + body):
        failures.append('the check reported a long function that says why')
    for f in failures:
        print('FAIL:', f)
    print(f'{len(files)} files checked; {len(failures)} failures')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
