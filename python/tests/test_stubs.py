"""The one stub file, bondlab/_native.pyi, against the built extension module: the same
functions and classes, the same parameter names, defaults and order. (The public API is
bondlab/__init__.py itself, annotated, with its docstrings: no second copy to drift.)"""

import ast
import inspect
from pathlib import Path

import bondlab
from bondlab import _native

STUB = Path(bondlab.__file__).with_name("_native.pyi")


def _params(fn: ast.FunctionDef):
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args]
    defaults = [None] * (len(names) - len(a.defaults)) + [ast.literal_eval(d) for d in a.defaults]
    return [(n, d) for n, d in zip(names, defaults) if n != "self"]


def _native_params(obj):
    sig = inspect.signature(obj)
    return [
        (p.name, None if p.default is inspect.Parameter.empty else p.default)
        for p in sig.parameters.values()
        if p.name not in ("self", "$self")
    ]


def test_the_stub_lists_every_native_function_and_class_with_its_signature():
    tree = ast.parse(STUB.read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    public = {k for k in dir(_native) if not k.startswith("_")}
    assert set(funcs) | set(classes) == public
    for name, fn in funcs.items():
        assert _params(fn) == _native_params(getattr(_native, name)), name
    for name, cls in classes.items():
        native = getattr(_native, name)
        for item in cls.body:
            if not isinstance(item, ast.FunctionDef):
                continue
            if any(isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list):
                assert hasattr(native, item.name), f"{name}.{item.name}"
                continue
            target = native if item.name == "__init__" else getattr(native, item.name)
            assert _params(item) == _native_params(target), f"{name}.{item.name}"
        stubbed = {i.name for i in cls.body if isinstance(i, ast.FunctionDef)} - {"__init__"}
        assert stubbed == {k for k in dir(native) if not k.startswith("_")}, name


def test_every_public_name_is_documented_and_annotated():
    for name in bondlab.__all__:
        obj = getattr(bondlab, name)
        assert obj.__doc__ and obj.__doc__.strip(), name
        if inspect.isfunction(obj):
            assert "return" in obj.__annotations__, name
