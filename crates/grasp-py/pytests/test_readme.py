"""The README's Python example runs as written and scores what it claims."""
import contextlib
import io
import os
import re

from conftest import WORKSPACE


def test_readme_example_runs(shared):
    readme = (WORKSPACE / "README.md").read_text()
    section = readme.split("## Python", 1)[1]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, "README.md has no ```python block in its Python section"
    code = blocks[0].replace('"../shared/', f'"{shared}/')
    assert len(code.strip().splitlines()) <= 14, "the README example should stay about ten lines"
    out = io.StringIO()
    cwd = os.getcwd()
    try:
        os.chdir(WORKSPACE)
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    printed = out.getvalue()
    m = re.match(r"success (\d\.\d{3}) ", printed)
    assert m, printed
    # Predictions are the first ground truth shifted by about 8 px: most images succeed.
    assert 0.5 <= float(m.group(1)) <= 1.0, printed
