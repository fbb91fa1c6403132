"""Agent files: an agent's state as arrays plus JSON, read back without executing anything.

A file is one ``.npz`` (read with ``allow_pickle=False``) holding a JSON document under
``AGENT_JSON`` and the state's arrays beside it. The JSON names the agent's class and describes
its state as a tree of plain values (numbers, strings, lists, tuples, dicts, sets), references to
arrays, tensors and parameters, numpy random generators, and objects of classes from roomenv's
own packages, scikit-learn and ``torch.nn`` (rebuilt with ``__new__`` and their saved
attributes, never by calling a constructor the file names). Any other class, in writing or in
reading, is refused with a :class:`AgentFileError` naming it. Files written before this format
(pickles) are refused: ``roomenv agent convert`` rewrites one you trust.
"""

from __future__ import annotations

import importlib
import io
import json
import zipfile
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch

from roomenv.errors import ConfigError

#: the entry of the .npz that holds the JSON document
AGENT_JSON = "__roomenv_agent__"
FORMAT = "roomenv-agent"
VERSION = 1
#: packages whose classes an agent file may name (their modules are imported, never the file's code)
TRUSTED_PACKAGES = ("agents", "roomenv", "sklearn", "torch.nn")
#: numpy random bit generators a saved generator may name
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
#: the first bytes of a pickle (protocol 2 and later)
PICKLE_MAGIC = b"\x80"


class AgentFileError(ConfigError):
    """An agent file that is not one this roomenv writes, or a state it cannot write safely."""


# ---------------------------------------------------------------------- writing
class _Writer:
    def __init__(self):
        self.arrays: dict[str, np.ndarray] = {}

    def array(self, value: np.ndarray) -> str:
        if value.dtype.hasobject:
            raise AgentFileError("an agent's state holds an array of Python objects, which an agent file "
                                 "cannot store")
        key = f"a{len(self.arrays)}"
        self.arrays[key] = value   # its memory order kept (np.save records it): BLAS sums in the same order
        return key

    def tensor(self, value: torch.Tensor) -> dict:
        data = value.detach().cpu()
        dtype = str(data.dtype).removeprefix("torch.")
        if data.dtype == torch.bfloat16:   # numpy has no bfloat16: stored as float32, restored exactly
            data = data.float()
        return {"ref": self.array(data.numpy()), "dtype": dtype}

    def encode(self, value, where: str):
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, (int, float)) and type(value) in (int, float):
            return value
        if isinstance(value, np.generic):
            return {"__t": "scalar", "dtype": value.dtype.str, "v": value.item()}
        if isinstance(value, np.ndarray):
            return {"__t": "array", "ref": self.array(value)}
        if isinstance(value, torch.nn.Parameter):
            return {"__t": "parameter", "requires_grad": bool(value.requires_grad), **self.tensor(value)}
        if isinstance(value, torch.Tensor):
            return {"__t": "tensor", **self.tensor(value)}
        if isinstance(value, np.dtype):
            return {"__t": "dtype", "v": value.str}
        if isinstance(value, torch.dtype):
            return {"__t": "torch_dtype", "v": str(value).removeprefix("torch.")}
        if isinstance(value, np.random.Generator):
            return {"__t": "generator", "state": self.encode(value.bit_generator.state, where)}
        if type(value) in (list, tuple, set, frozenset):
            items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
            encoded = [self.encode(item, f"{where}[{i}]") for i, item in enumerate(items)]
            return encoded if type(value) is list else {"__t": type(value).__name__, "v": encoded}
        if type(value) in (dict, OrderedDict):
            return {"__t": "odict" if type(value) is OrderedDict else "dict",
                    "v": [[self.encode(k, f"{where} key"), self.encode(v, f"{where}[{k!r}]")] for k, v in value.items()]}
        if isinstance(value, type):
            return {"__t": "class", "v": _trusted_name(value, where)}
        return self.instance(value, where)

    def instance(self, value, where: str) -> dict:
        name = _trusted_name(type(value), where)
        state = value.__getstate__()
        if not isinstance(state, dict):
            raise AgentFileError(f"{where}: a {name} whose state is a {type(state).__name__}, not its attributes, "
                                 "cannot be stored in an agent file")
        return {"__t": "object", "class": name, "state": self.encode(state, f"{where}.{name}")}


def _trusted_name(cls: type, where: str) -> str:
    name = f"{cls.__module__}:{cls.__qualname__}"
    if not _is_trusted_module(cls.__module__) or "<" in cls.__qualname__:
        raise AgentFileError(f"{where}: an agent file stores only roomenv, scikit-learn and torch.nn objects, "
                             f"not a {name}")
    return name


def _is_trusted_module(module: str) -> bool:
    return any(module == package or module.startswith(package + ".") for package in TRUSTED_PACKAGES)


def write_agent_file(path: Path, agent_class: str, state: dict):
    """Write ``state`` (an agent's attributes) as an agent file of class ``agent_class``."""
    writer = _Writer()
    document = {"format": FORMAT, "version": VERSION, "agent_class": agent_class,
                "state": writer.encode(state, "agent")}
    text = json.dumps(document, allow_nan=True)
    arrays = {AGENT_JSON: np.array(text), **writer.arrays}
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(buffer.getvalue())
    partial.replace(path)


# ---------------------------------------------------------------------- reading
class _Reader:
    def __init__(self, path: Path, arrays):
        self.path, self.arrays = path, arrays

    def fail(self, message: str):
        raise AgentFileError(f"{self.path}: not an agent file written by Agent.save ({message})")

    def array(self, node: dict) -> np.ndarray:
        key = node.get("ref")
        if not isinstance(key, str) or key == AGENT_JSON or key not in self.arrays.files:
            self.fail(f"it refers to an array {key!r} it does not hold")
        try:
            return self.arrays[key]
        except ValueError as error:   # an object array: np.load refuses to unpickle it
            self.fail(f"array {key!r}: {error}")

    def tensor(self, node: dict) -> torch.Tensor:
        dtype = getattr(torch, str(node.get("dtype")), None)
        if not isinstance(dtype, torch.dtype):
            self.fail(f"unknown tensor dtype {node.get('dtype')!r}")
        return torch.from_numpy(np.array(self.array(node))).to(dtype)

    def decode(self, node):
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if isinstance(node, list):
            return [self.decode(item) for item in node]
        if not isinstance(node, dict) or not isinstance(node.get("__t"), str):
            self.fail(f"an entry {str(node)[:60]!r} of no known kind")
        kind = node["__t"]
        try:
            return self._decode(kind, node)
        except AgentFileError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError, OverflowError) as error:
            self.fail(f"a {kind} entry it cannot read ({type(error).__name__}: {error})")

    def _decode(self, kind: str, node: dict):
        if kind == "scalar":
            return np.array(node["v"], dtype=np.dtype(node["dtype"]))[()]
        if kind == "array":
            return self.array(node)
        if kind == "tensor":
            return self.tensor(node)
        if kind == "parameter":
            return torch.nn.Parameter(self.tensor(node), requires_grad=bool(node["requires_grad"]))
        if kind == "dtype":
            dtype = np.dtype(node["v"])
            if dtype.hasobject:
                self.fail("an object dtype")
            return dtype
        if kind == "torch_dtype":
            dtype = getattr(torch, str(node["v"]), None)
            if not isinstance(dtype, torch.dtype):
                self.fail(f"unknown tensor dtype {node['v']!r}")
            return dtype
        if kind == "generator":
            state = self.decode(node["state"])
            name = state.get("bit_generator") if isinstance(state, dict) else None
            if name not in BIT_GENERATORS:
                self.fail(f"unknown random generator {name!r}")
            bit_generator = getattr(np.random, name)()
            bit_generator.state = state
            return np.random.Generator(bit_generator)
        if kind in ("tuple", "set", "frozenset"):
            items = [self.decode(item) for item in _listed(node["v"], kind, self)]
            return {"tuple": tuple, "set": set, "frozenset": frozenset}[kind](items)
        if kind in ("dict", "odict"):
            pairs = _listed(node["v"], kind, self)
            if not all(isinstance(pair, list) and len(pair) == 2 for pair in pairs):
                self.fail(f"a {kind} entry whose items are not [key, value] pairs")
            made = {self.decode(k): self.decode(v) for k, v in pairs}
            return OrderedDict(made) if kind == "odict" else made
        if kind == "class":
            return self.trusted_class(node["v"])
        if kind == "object":
            cls = self.trusted_class(node["class"])
            state = self.decode(node["state"])
            if not isinstance(state, dict):
                self.fail(f"the state of a {node['class']} is not its attributes")
            made = cls.__new__(cls)
            if hasattr(made, "__setstate__"):
                made.__setstate__(state)
            else:
                made.__dict__.update(state)
            return made
        self.fail(f"an entry of unknown kind {kind!r}")

    def trusted_class(self, name) -> type:
        cls = class_named(name)
        if cls is None:
            self.fail(f"it names a class {str(name)[:80]!r}, which is not a roomenv, scikit-learn or torch.nn class "
                      "this installation has")
        return cls


def _listed(value, kind: str, reader: _Reader) -> list:
    if not isinstance(value, list):
        reader.fail(f"a {kind} entry without a list of items")
    return value


def class_named(name) -> type | None:
    """The class ``"module:Qualname"`` names when its module is in TRUSTED_PACKAGES, else None.
    Only modules of those installed packages are imported; nothing in the name is executed."""
    module, _, qualname = str(name).partition(":")
    if not _is_trusted_module(module) or not qualname or not all(part.isidentifier() for part in qualname.split(".")):
        return None
    try:
        found = importlib.import_module(module)
    except ImportError:
        return None
    for part in qualname.split("."):
        found = getattr(found, part, None)
    if not isinstance(found, type) or not _is_trusted_module(found.__module__):
        return None
    return found


def read_agent_file(path: Path) -> tuple[str, dict]:
    """(the agent's class name, its state) from an agent file; an :class:`AgentFileError` naming the
    file for anything else, a pickle included (which is refused before any of it is read)."""
    with open(path, "rb") as handle:
        head = handle.read(2)
    if head[:1] == PICKLE_MAGIC:
        raise AgentFileError(f"{path} is a pickle (an agent file from roomenv before 0.4, or not roomenv's): "
                             "pickles can run code when opened, so roomenv does not open them. If you trust "
                             f"where it came from, convert it once: roomenv agent convert {path} NEW.agent")
    if head != b"PK" or not zipfile.is_zipfile(path):
        raise AgentFileError(f"{path}: not an agent file written by Agent.save (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as arrays:
            document = json.loads(str(arrays[AGENT_JSON][()]))
            reader = _Reader(path, arrays)
            if not isinstance(document, dict) or document.get("format") != FORMAT:
                reader.fail(f"no {FORMAT} document")
            if document.get("version") != VERSION:
                reader.fail(f"format version {document.get('version')!r}; this roomenv reads version {VERSION}")
            state = reader.decode(document.get("state"))
    except AgentFileError:
        raise
    except (KeyError, ValueError, OSError, zipfile.BadZipFile, RecursionError, EOFError) as error:
        raise AgentFileError(f"{path}: not an agent file written by Agent.save ({type(error).__name__}: "
                             f"{str(error)[:200]})") from None
    if not isinstance(state, dict):
        raise AgentFileError(f"{path}: not an agent file written by Agent.save (its state is not a dict)")
    return str(document.get("agent_class")), state
