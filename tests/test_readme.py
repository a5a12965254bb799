"""The README's Python examples run as written."""

import doctest
import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples(monkeypatch):
    monkeypatch.chdir(README.parent)  # the examples use paths relative to the repository
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    globs: dict = {}
    for block in blocks:
        if "../shared/data" in block and not (README.parent.parent / "shared" / "data").exists():
            continue  # the example reads the shared data, absent from a user's clone
        test = doctest.DocTestParser().get_doctest(block, globs, "README", str(README), 0)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
        runner.run(test, clear_globs=False)
        globs.update(test.globs)
        assert runner.failures == 0 and runner.tries > 0


def test_readme_names_the_two_setup_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
