"""Every example in the docstrings runs and prints what it says."""

import doctest

import magbeads
import magbeads._magbeads as extension


def test_the_docstring_examples_run():
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    objects = [magbeads] + [getattr(extension, n) for n in dir(extension) if not n.startswith("_")]
    examples = 0
    for obj in objects:
        for test in finder.find(obj, globs={"magbeads": magbeads}):
            examples += len(test.examples)
            runner.run(test)
    assert runner.failures == 0, f"{runner.failures} docstring examples failed (printed above)"
    assert examples >= 30, examples
