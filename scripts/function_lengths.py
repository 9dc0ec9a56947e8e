#!/usr/bin/env python3
"""Lists the functions and lambdas of C++ sources longer than a limit (default 120 lines).

Usage: function_lengths.py [--max N] [--except FILE:NAME]... FILE_OR_DIR...
exit 1 if any function not excepted is longer, 0 otherwise. --except names a known long function
still to be split (FILE is a path suffix, NAME the text before its parameter list), so that the
check still catches every new one.
A function is a brace block whose header ends in a parameter list (with optional qualifiers or
a trailing return type) and is not a control statement; its length counts the lines from the
header's first line to the closing brace. Comments, strings and character literals are ignored.
"""
import os
import re
import sys

CONTROL = re.compile(r'^(if|for|while|switch|catch|else\s+if|do)\b')
HEADER_END = re.compile(r'\)\s*(const|noexcept(\([^)]*\))?|override|final|mutable|&|&&|\s|->\s*[\w:<>,\s\*&]+)*$')


def strip(text):
    """Comments, strings and char literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith('//', i):
            j = text.find('\n', i)
            j = n if j < 0 else j
            out.append(' ' * (j - i)); i = j
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = ')' + (m.group(1) if m else '') + '"'
            j = text.find(end, i)
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif c in '"\'':
            j = i + 1
            while j < n and text[j] != c and text[j] != '\n':
                j += 2 if text[j] == '\\' else 1
            j = min(j + 1, n)
            out.append(' ' * (j - i)); i = j
        else:
            out.append(c); i += 1
    return ''.join(out)


def functions(path):
    text = strip(open(path, encoding='utf-8', errors='replace').read())
    stack, last_stop = [], 0
    for i, c in enumerate(text):
        if c == '{':
            header = text[last_stop:i]
            h = ' '.join(header.split())
            is_fn = bool(HEADER_END.search(h)) and not CONTROL.match(h) and h != ''
            start = last_stop + (len(header) - len(header.lstrip()))
            stack.append((is_fn, text.count('\n', 0, start) + 1, h))
            last_stop = i + 1
        elif c == '}':
            if stack:
                is_fn, line, h = stack.pop()
                if is_fn:
                    end = text.count('\n', 0, i) + 1
                    name = re.sub(r'\s*\(.*', '', h)[-60:] or h[:60]
                    yield line, end - line + 1, name
            last_stop = i + 1
        elif c == ';':
            last_stop = i + 1


def main(argv):
    limit, excepted = 120, []
    while len(argv) > 1 and argv[0] in ('--max', '--except'):
        if argv[0] == '--max':
            limit = int(argv[1])
        else:
            excepted.append(argv[1].rsplit(':', 1))
        argv = argv[2:]
    files = []
    for a in argv:
        if os.path.isdir(a):
            for root, _, names in os.walk(a):
                files += [os.path.join(root, x) for x in sorted(names) if x.endswith(('.cpp', '.hpp', '.h'))]
        else:
            files.append(a)
    bad = 0
    for f in sorted(files):
        for line, length, name in functions(f):
            if length > limit and not any(f.endswith(ef) and name.endswith(en) for ef, en in excepted):
                print(f'{f}:{line}: {length} lines: {name}')
                bad += 1
    if bad:
        print(f'{bad} function(s) over {limit} lines')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
