"""The kernel-size counter counts code lines, never docs or comments."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("kernel_size", ROOT / "benchmarks" / "kernel_size.py")
kernel_size = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(kernel_size)


def test_docstrings_comments_and_blank_lines_do_not_count():
    source = '''"""Module
docstring."""

# a comment
import os   # trailing comment: the line counts


class A:
    """Class docstring."""

    def f(self):
        """Function
        docstring."""
        return 1
'''
    # import, class, def, return
    assert kernel_size.count(source) == 4


def test_a_string_that_is_not_a_docstring_counts_every_line():
    source = 'x = 1\ny = """a\nb\nc"""\n'
    assert kernel_size.count(source) == 4


def test_a_bracketed_expression_counts_each_line_it_spans():
    source = "f(1,\n  2,\n\n  3)\n"
    assert kernel_size.count(source) == 3


def test_main_prints_a_total_that_is_the_sum_of_modules(tmp_path, capsys):
    (tmp_path / "a.py").write_text('"""Doc."""\nx = 1\n')
    (tmp_path / "b.py").write_text("y = 2\nz = 3\n")
    kernel_size.main([str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert out["modules"] == {"a.py": 1, "b.py": 2}
    assert out["total"] == 3
