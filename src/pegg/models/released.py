"""Released weights of the lineage, read without its code and mapped onto pegg's networks
(the files and their formats: ``docs/protocol.md`` section 13).

The public files are written by ``torch.save`` in one of two containers:

- torch's **zip** format (torch >= 1.6): ``<name>/data.pkl`` (the pickle) and one raw storage per
  ``<name>/data/<key>`` entry;
- torch's **legacy** format (before 1.6): pickles of the magic number ``0x1950a86a20f9469cfc6c``,
  the protocol ``1001`` and a system-info dict, then the object's pickle, then the list of storage
  keys, then each storage as its element count (int64, little-endian) and its raw bytes.

Either holds a state dict (``*_statedict.pt``, GG-CNN / GG-CNN2 files) or a whole pickled network
(PEGG-Net's ``epoch_NN_iou_0.XX``, GR-ConvNet's releases). The pickle is read by an unpickler
that resolves only an allow-list of globals: the original networks' classes, the ``torch.nn``
layer classes they contain, ``collections.OrderedDict``, ``set``, torch's storage types and tensor
rebuild functions. Each class becomes an inert stand-in that only records its pickled attributes
and each tensor a reference into its storage, so no code from the file runs; any other global is
refused with an error naming it. Only the tensors (and GR-ConvNet's dropout setting) are kept.

The architecture is recognised from the tensor names (or given), its options (input channels,
GR-ConvNet's channel size) from their shapes, and every original tensor is renamed to the pegg
module that holds the same layer (each network file's ``ORIGINAL``, :mod:`pegg.models.original`);
the names and shapes must match exactly.

Example::

    released = read_released("cornell-randsplit-rgbd-grconvnet3-drop1-ch16/epoch_30_iou_0.97")
    net = released.build()  # a pegg GRConvNet(in_channels=4, channel_size=16, dropout=0.1)
"""

from __future__ import annotations

import collections
import io
import math
import pickle
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn

from pegg.errors import UserError
from pegg.provenance import sha256_of

from . import ggcnn, ggcnn2, grconvnet, pegg_net
from .names import RELEASED_NETWORKS
from .original import Original
from .registry import build_model

__all__ = [
    "ORIGINAL_LAYERS",
    "RELEASED_MODELS",
    "ReleasedWeights",
    "ReleasedWeightsError",
    "TorchFileContent",
    "original_names",
    "read_released",
    "read_torch_tensors",
]

LEGACY_MAGIC_NUMBER = 0x1950A86A20F9469CFC6C
LEGACY_PROTOCOL_VERSION = 1001


class ReleasedWeightsError(UserError, ValueError):
    """A file that is not released weights pegg can read; the message starts with the file."""

    kind = "released weights error"


# --- the restricted unpickler ---------------------------------------------------------------

#: Classes a pickled network of the lineage may contain, by module. Each maps to a stand-in.
ALLOWED_CLASSES: dict[str, tuple[str, ...]] = {
    "models.peggnet": ("PEGG_NET", "Conv_Bn_Activation", "ResBlock", "SPP", "PixelShuffle", "Mish"),
    "inference.models.grconvnet3": ("GenerativeResnet", "ResidualBlock"),
    "models.ggcnn": ("GGCNN",),
    "models.ggcnn2": ("GGCNN2",),
    "torch.nn.modules.conv": ("Conv2d", "ConvTranspose2d"),
    "torch.nn.modules.batchnorm": ("BatchNorm2d",),
    "torch.nn.modules.dropout": ("Dropout",),
    "torch.nn.modules.container": ("Sequential", "ModuleList"),
    "torch.nn.modules.activation": ("ReLU",),
    "torch.nn.modules.pooling": ("MaxPool2d",),
    "torch.nn.modules.upsampling": ("UpsamplingBilinear2d",),
}

#: torch's storage classes (``torch.FloatStorage``, ...; also under ``torch.cuda`` in files
#: written from a GPU) and the dtype of their elements.
_STORAGE_DTYPES: dict[str, torch.dtype] = {
    "DoubleStorage": torch.float64,
    "FloatStorage": torch.float32,
    "HalfStorage": torch.float16,
    "BFloat16Storage": torch.bfloat16,
    "LongStorage": torch.int64,
    "IntStorage": torch.int32,
    "ShortStorage": torch.int16,
    "CharStorage": torch.int8,
    "ByteStorage": torch.uint8,
    "BoolStorage": torch.bool,
    "UntypedStorage": torch.uint8,
}


class _StandIn:
    """Inert stand-in for an allowed class: records the pickled attribute dict, runs nothing."""

    original = ""

    def __setstate__(self, state: Any) -> None:
        self.state = state if isinstance(state, dict) else {}


@dataclass(frozen=True)
class _StorageType:
    name: str
    dtype: torch.dtype


@dataclass(frozen=True)
class _StorageRef:
    """A storage of the file: ``key`` of its bytes, element type, count, offset in the root."""

    key: str
    dtype: torch.dtype
    numel: int
    base: int = 0


@dataclass(frozen=True)
class _TensorRef:
    """A tensor as the pickle describes it: a strided view of a storage (in elements)."""

    storage: _StorageRef
    offset: int
    size: tuple[int, ...]
    stride: tuple[int, ...]


def _rebuild_tensor(storage: Any, offset: int, size: Any, stride: Any, *_: Any) -> _TensorRef:
    if not isinstance(storage, _StorageRef):
        raise pickle.UnpicklingError(f"a tensor without a storage ({type(storage).__name__})")
    return _TensorRef(storage, int(offset), tuple(map(int, size)), tuple(map(int, stride)))


def _rebuild_parameter(data: Any, *_: Any) -> Any:
    return data


_ALLOWED_FUNCTIONS: dict[tuple[str, str], Callable[..., Any]] = {
    ("torch._utils", "_rebuild_tensor"): _rebuild_tensor,
    ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
    ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
    ("torch._utils", "_rebuild_parameter_with_state"): _rebuild_parameter,
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("builtins", "set"): set,
}


class _RefusedGlobal(pickle.UnpicklingError):
    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.name = name


_stand_ins: dict[str, type[_StandIn]] = {}


def _stand_in(module: str, name: str) -> type[_StandIn]:
    path = f"{module}.{name}"
    if path not in _stand_ins:
        _stand_ins[path] = type(name, (_StandIn,), {"original": path, "__module__": __name__})
    return _stand_ins[path]


class _RestrictedUnpickler(pickle.Unpickler):
    """Resolves only the allow-list; storages become ``_StorageRef``s (their bytes are not read)."""

    def find_class(self, module: str, name: str) -> Any:
        module = "builtins" if module == "__builtin__" else module
        if name in ALLOWED_CLASSES.get(module, ()):
            return _stand_in(module, name)
        if (module, name) in _ALLOWED_FUNCTIONS:
            return _ALLOWED_FUNCTIONS[module, name]
        if module in ("torch", "torch.cuda") and name in _STORAGE_DTYPES:  # read to the CPU
            return _StorageType(name, _STORAGE_DTYPES[name])
        raise _RefusedGlobal(f"{module}.{name}")

    def persistent_load(self, pid: Any) -> Any:
        if not isinstance(pid, tuple) or not pid:
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        kind = pid[0].decode("ascii") if isinstance(pid[0], bytes) else pid[0]
        if kind == "module" and len(pid) == 4:  # legacy: the class of a pickled module
            return pid[1]
        if kind == "storage" and len(pid) in (5, 6):
            storage_type, key, numel = pid[1], str(pid[2]), int(pid[4])
            if not isinstance(storage_type, _StorageType):
                raise pickle.UnpicklingError(f"storage of unknown type {storage_type!r}")
            view = pid[5] if len(pid) == 6 else None
            base = int(view[1]) if view else 0
            return _StorageRef(key, storage_type.dtype, numel, base)
        raise pickle.UnpicklingError(f"unknown persistent id {pid[:1]!r}")


def _unpickle(stream: io.BytesIO) -> Any:
    return _RestrictedUnpickler(stream).load()


# --- the two containers ---------------------------------------------------------------------


def _read_zip(data: bytes) -> tuple[Any, Callable[[str], bytes]]:
    archive = zipfile.ZipFile(io.BytesIO(data))
    pickles = [n for n in archive.namelist() if n.endswith("data.pkl")]
    if len(pickles) != 1:
        raise pickle.UnpicklingError(f"a zip file with {len(pickles)} data.pkl entries, not 1")
    prefix = pickles[0][: -len("data.pkl")]
    names = set(archive.namelist())
    if f"{prefix}byteorder" in names and archive.read(f"{prefix}byteorder") != b"little":
        raise pickle.UnpicklingError("storages written big-endian; only little-endian is read")
    for info in archive.infolist():  # a compressed entry may claim more than the file holds
        if info.file_size > len(data):
            raise pickle.UnpicklingError(
                f"entry {info.filename} declares {info.file_size} bytes; the file holds {len(data)}"
            )
    obj = _unpickle(io.BytesIO(archive.read(pickles[0])))
    return obj, lambda key: archive.read(f"{prefix}data/{key}")


def _read_legacy(data: bytes) -> tuple[Any, Callable[[str], bytes]]:
    stream = io.BytesIO(data)
    if _unpickle(stream) != LEGACY_MAGIC_NUMBER:
        raise pickle.UnpicklingError("no torch magic number")
    protocol = _unpickle(stream)
    if protocol != LEGACY_PROTOCOL_VERSION:
        raise pickle.UnpicklingError(f"torch legacy protocol {protocol!r}, expected 1001")
    info = _unpickle(stream)
    if isinstance(info, dict) and not info.get("little_endian", True):
        raise pickle.UnpicklingError("storages written big-endian; only little-endian is read")
    obj = _unpickle(stream)
    keys = _unpickle(stream)
    if not isinstance(keys, list):
        raise pickle.UnpicklingError("no list of storage keys after the pickle")
    element_sizes = _storage_element_sizes(obj)
    storages: dict[str, bytes] = {}
    for key in map(str, keys):
        header = stream.read(8)
        if len(header) != 8:
            raise EOFError(f"storage {key}: no element count (file truncated)")
        count = int.from_bytes(header, "little", signed=True)
        if key not in element_sizes or count < 0:
            raise pickle.UnpicklingError(f"storage {key} of {count} elements is not referenced")
        nbytes = count * element_sizes[key]
        if nbytes > len(data) - stream.tell():
            raise EOFError(f"storage {key}: {nbytes} bytes declared, more than the file holds")
        storages[key] = stream.read(nbytes)
        if len(storages[key]) != nbytes:
            raise EOFError(f"storage {key}: {len(storages[key])} of {nbytes} bytes (truncated)")
    return obj, lambda key: storages[key]


def _storage_element_sizes(obj: Any) -> dict[str, int]:
    sizes: dict[str, int] = {}
    for ref in _tensor_refs(obj):
        sizes[ref.storage.key] = torch.empty(0, dtype=ref.storage.dtype).element_size()
    return sizes


def _tensor_refs(obj: Any) -> list[_TensorRef]:
    """Every tensor reference in a pickled object tree (containers and stand-in states)."""
    found, stack, seen = [], [obj], set()
    while stack:
        item = stack.pop()
        if id(item) in seen:
            continue
        seen.add(id(item))
        if isinstance(item, _TensorRef):
            found.append(item)
        elif isinstance(item, _StandIn):
            stack.append(getattr(item, "state", {}))
        elif isinstance(item, Mapping):
            stack.extend(item.values())
        elif isinstance(item, (list, tuple, set)):
            stack.extend(item)
    return found


#: The most dimensions, and the longest name, a tensor of a released network may have.
_MAX_DIMS, _MAX_NAME = 8, 256


def _check_refs(refs: Mapping[str, _TensorRef], file_size: int) -> None:
    """Refuse, before any tensor is built, names that are not plain dotted identifiers, shapes
    with more than ``_MAX_DIMS`` dimensions or negative sides or strides, a tensor with more
    elements than its storage declares (a stride-0 expansion) or reaching past it, and storages
    declaring more bytes than the whole file holds (``file_size``)."""
    declared: dict[str, int] = {}
    for name, ref in refs.items():
        if not (0 < len(name) <= _MAX_NAME and name.replace(".", "_").replace("_", "a").isalnum()):
            raise pickle.UnpicklingError(f"a tensor named {name[:_MAX_NAME]!r}")
        size, stride, storage = ref.size, ref.stride, ref.storage
        if len(size) > _MAX_DIMS or len(stride) != len(size):
            raise pickle.UnpicklingError(f"{name}: shape {size[:_MAX_DIMS]} with strides")
        if min((*size, *stride, ref.offset, storage.base, storage.numel), default=0) < 0:
            raise pickle.UnpicklingError(f"{name}: negative size, stride or offset")
        numel = math.prod(size)
        if numel > storage.numel:
            raise pickle.UnpicklingError(
                f"{name}: shape {size} ({numel} elements) from a storage of {storage.numel}"
            )
        reach = sum((n - 1) * st for n, st in zip(size, stride, strict=True))
        last = storage.base + ref.offset + reach
        if numel and last >= storage.numel:
            raise pickle.UnpicklingError(
                f"{name}: shape {size} reaches past its storage {storage.key} "
                f"({storage.numel} elements)"
            )
        element = torch.empty(0, dtype=storage.dtype).element_size()
        declared[storage.key] = max(declared.get(storage.key, 0), storage.numel * element)
    if sum(declared.values()) > file_size:
        raise pickle.UnpicklingError(
            f"its storages declare {sum(declared.values())} bytes; the file holds {file_size}"
        )


def _materialise(ref: _TensorRef, storage_bytes: Callable[[str], bytes]) -> torch.Tensor:
    data = storage_bytes(ref.storage.key)
    element = torch.empty(0, dtype=ref.storage.dtype).element_size()
    flat = (
        torch.frombuffer(bytearray(data), dtype=ref.storage.dtype)
        if data
        else torch.empty(0, dtype=ref.storage.dtype)
    )
    start = ref.storage.base + ref.offset
    if any(s == 0 for s in ref.size):
        return torch.empty(ref.size, dtype=ref.storage.dtype)
    last = start + sum((s - 1) * st for s, st in zip(ref.size, ref.stride, strict=True))
    if start < 0 or last >= flat.numel() or min(ref.stride, default=0) < 0:
        raise pickle.UnpicklingError(
            f"a tensor of shape {ref.size} reaches past its storage {ref.storage.key} "
            f"({len(data) // element} elements)"
        )
    return torch.as_strided(flat, ref.size, ref.stride, start).clone()


@dataclass(frozen=True)
class TorchFileContent:
    """What a torch file holds, as far as pegg keeps it.

    ``tensors``: name -> tensor in the original's state-dict order; ``container``: ``zip`` or
    ``legacy``; ``original``: the pickled network's class (``models.peggnet.PEGG_NET``) or
    ``None`` for a state dict; ``attributes``: the pickled network's non-module attributes
    (plain values only) by module name (``""`` = the network itself).
    """

    tensors: dict[str, torch.Tensor]
    container: str
    original: str | None
    attributes: dict[str, dict[str, Any]] = field(default_factory=dict)


def _plain_attributes(state: Mapping[str, Any]) -> dict[str, Any]:
    return {
        k: v
        for k, v in state.items()
        if not k.startswith("_") and isinstance(v, (bool, int, float, str, type(None)))
    }


def _module_tensors(
    module: _StandIn, prefix: str, tensors: dict[str, _TensorRef], attrs: dict[str, dict]
) -> None:
    state = getattr(module, "state", {})
    attrs[prefix.rstrip(".")] = _plain_attributes(state)
    skipped = state.get("_non_persistent_buffers_set") or set()
    for group in ("_parameters", "_buffers"):
        for name, value in (state.get(group) or {}).items():
            if value is None or (group == "_buffers" and name in skipped):
                continue
            if not isinstance(value, _TensorRef):
                raise pickle.UnpicklingError(f"{prefix}{name} is a {type(value).__name__}")
            tensors[prefix + name] = value
    for name, child in (state.get("_modules") or {}).items():
        if child is None:
            continue
        if not isinstance(child, _StandIn):
            raise pickle.UnpicklingError(f"submodule {prefix}{name} is a {type(child).__name__}")
        _module_tensors(child, f"{prefix}{name}.", tensors, attrs)


def read_torch_tensors(path: str | Path, data: bytes | None = None) -> TorchFileContent:
    """The tensors of a torch file (zip or legacy format) holding a state dict or a pickled
    network, read with the restricted unpickler (module docstring); ``data``: the file's bytes
    if already read. Raises ``ReleasedWeightsError`` (message starting with the file) for a file
    of another kind, a truncated one, or one referring to a class outside ``ALLOWED_CLASSES``."""
    path = Path(path)
    if data is None:
        data = _read_bytes(path)
    if data.startswith(b"version https://git-lfs"):
        raise ReleasedWeightsError(
            f"{path}: a Git LFS pointer, not the weights; fetch them with `git lfs pull`"
        )
    container = "zip" if data[:4] == b"PK\x03\x04" else "legacy"
    try:
        obj, storage_bytes = (_read_zip if container == "zip" else _read_legacy)(data)
        refs: dict[str, _TensorRef] = {}
        attrs: dict[str, dict[str, Any]] = {}
        if isinstance(obj, _StandIn):
            _module_tensors(obj, "", refs, attrs)
            original = type(obj).original
        elif (
            isinstance(obj, Mapping)
            and obj
            and all(isinstance(k, str) and isinstance(v, _TensorRef) for k, v in obj.items())
        ):
            refs, original = dict(obj), None
        else:
            raise pickle.UnpicklingError(
                f"it holds a {type(obj).__name__}, neither a state dict nor a network"
            )
        _check_refs(refs, len(data))
        tensors = {name: _materialise(ref, storage_bytes) for name, ref in refs.items()}
    except _RefusedGlobal as refused:
        known = ", ".join(f"{m}.{c}" for m, names in ALLOWED_CLASSES.items() for c in names[:1])
        raise ReleasedWeightsError(
            f"{path}: refers to {refused.name}, which is not a class of the released networks "
            f"(known: {known}, their torch.nn layers, tensors and storages); nothing of it was run"
        ) from None
    except (pickle.UnpicklingError, EOFError, zipfile.BadZipFile, KeyError, ValueError) as error:
        raise ReleasedWeightsError(f"{path}: not a readable torch file ({error})") from None
    except (TypeError, AttributeError, IndexError, RuntimeError, OverflowError) as error:
        raise ReleasedWeightsError(
            f"{path}: not a readable torch file ({type(error).__name__}: {error})"
        ) from None
    return TorchFileContent(tensors, container, original, attrs)


def _read_bytes(path: Path) -> bytes:
    if not path.is_file():
        problem = "a folder, not a file" if path.is_dir() else "no such file"
        raise ReleasedWeightsError(f"{path}: {problem}")
    return path.read_bytes()


# --- the released networks ------------------------------------------------------------------

#: The released networks by pegg model name, each declared in its network's file.
RELEASED_MODELS: dict[str, Original] = dict(
    zip(
        RELEASED_NETWORKS,
        (pegg_net.ORIGINAL, grconvnet.ORIGINAL, ggcnn.ORIGINAL, ggcnn2.ORIGINAL),
        strict=True,
    )
)

#: Original layer prefix -> pegg module prefix, per released model (layer order of both).
ORIGINAL_LAYERS: dict[str, list[tuple[str, str]]] = {
    name: original.layers for name, original in RELEASED_MODELS.items()
}


@dataclass(frozen=True)
class ReleasedWeights:
    """Released weights read and renamed for pegg.

    ``model``: ``build_model`` keyword arguments (``name``, ``in_channels``, options);
    ``state_dict``: pegg's tensor names -> tensors; ``folder``: what the release folder's name says
    (``dataset``, ``modality``, ``input_size``; empty when it is not a release folder);
    ``default_input_size``: the side the original was trained at by default (pixels).
    """

    source: Path
    sha256: str
    container: str
    original: str | None
    model: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    default_input_size: int
    folder: dict[str, Any] = field(default_factory=dict)

    @property
    def title(self) -> str:
        return RELEASED_MODELS[self.model["name"]].title

    @property
    def format(self) -> str:
        """The container and content, e.g. ``torch zip file, state dict``."""
        container = "torch zip file" if self.container == "zip" else "torch legacy (pre-1.6) file"
        return f"{container}, {f'pickled {self.original}' if self.original else 'state dict'}"

    def build(self) -> nn.Module:
        """The pegg network with these weights, in eval mode."""
        net = build_model(**self.model)
        net.load_state_dict(self.state_dict, strict=True)
        return net.eval()


def _few(names: list[str], limit: int = 6) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "") or "none"


def _detect(path: Path, content: TorchFileContent) -> str:
    by_class = [n for n, r in RELEASED_MODELS.items() if content.original in r.classes]
    if by_class:
        return by_class[0]
    found = list(content.tensors)
    matches = [n for n, r in RELEASED_MODELS.items() if set(r.signature) <= set(found)]
    if len(matches) == 1:
        return matches[0]
    expected = "; ".join(
        f"{r.title} ({', '.join(r.signature)}, ...)" for r in RELEASED_MODELS.values()
    )
    raise ReleasedWeightsError(
        f"{path}: the weights of no released network: found {_few(found)}; "
        f"expected the tensors of one of: {expected} (or name it with model=...)"
    )


def _options(name: str, content: TorchFileContent, in_channels: int) -> dict[str, Any]:
    options = RELEASED_MODELS[name].options(content.tensors, content.attributes)
    return {"name": name, "in_channels": in_channels, **options}


def original_names(name: str, pegg_names: list[str]) -> dict[str, str]:
    """Original tensor name -> pegg tensor name for ``pegg_names`` of model ``name``."""
    names: dict[str, str] = {}
    for key in pegg_names:
        pairs = [(o, p) for o, p in ORIGINAL_LAYERS[name] if key.startswith(p + ".")]
        if len(pairs) != 1:
            raise RuntimeError(f"ORIGINAL_LAYERS[{name!r}] maps {key} {len(pairs)} times")
        original, prefix = pairs[0]
        names[original + key[len(prefix) :]] = key
    return names


def _renamed(
    path: Path, name: str, content: TorchFileContent, model: dict[str, Any]
) -> dict[str, torch.Tensor]:
    """The file's tensors under pegg's names; raises unless names and shapes match exactly."""
    ours = build_model(**model).state_dict()
    expected = original_names(name, list(ours))
    found = content.tensors
    missing = [k for k in expected if k not in found]
    unexpected = [k for k in found if k not in expected]
    shapes = [
        f"{k} {tuple(found[k].shape)} (expected {tuple(ours[expected[k]].shape)})"
        for k in expected
        if k in found and found[k].shape != ours[expected[k]].shape
    ]
    if missing or unexpected or shapes:
        title = RELEASED_MODELS[name].title
        raise ReleasedWeightsError(
            f"{path}: not the weights of {title} ({name}, {model['in_channels']} input "
            f"channels): expected {len(expected)} tensors, found {len(found)}; "
            f"missing: {_few(missing)}; unexpected: {_few(unexpected)}; "
            f"other shape: {_few(shapes, 3)}"
        )
    return {pegg: found[original].clone() for original, pegg in expected.items()}


def read_released(
    path: str | Path, model: str | None = None, data: bytes | None = None
) -> ReleasedWeights:
    """Read released weights (any format of the module docstring) for pegg's ``model``.

    ``model`` (``pegg``, ``grconvnet``, ``ggcnn``, ``ggcnn2``) is detected from the pickled class
    or the tensor names when ``None``; input channels and GR-ConvNet's ``channel_size`` come from
    the tensor shapes, its ``dropout`` from a pickled network's attributes (0 for a state dict).
    Raises ``ReleasedWeightsError`` naming the file for an unreadable file, an unknown network,
    or tensors that do not match ``model`` (listing what was expected and what was found).
    """
    path = Path(path)
    data = _read_bytes(path) if data is None else data
    content = read_torch_tensors(path, data)
    if model is not None and model not in RELEASED_MODELS:
        raise ReleasedWeightsError(
            f"{path}: model={model!r} has no released weights; "
            f"expected one of {', '.join(RELEASED_MODELS)}"
        )
    name = model or _detect(path, content)
    released = RELEASED_MODELS[name]
    first = content.tensors.get(released.first_conv)
    if first is None or first.dim() != 4:
        expected = original_names(name, list(build_model(name, 1).state_dict()))
        raise ReleasedWeightsError(
            f"{path}: not the weights of {released.title} ({name}): expected {len(expected)} "
            f"tensors ({_few(list(expected))}), found {len(content.tensors)} "
            f"({_few(list(content.tensors))})"
        )
    in_channels = int(first.shape[1])
    options = _options(name, content, in_channels)
    folder: dict[str, Any] = {}
    match = released.folder.search(path.parent.name) if released.folder else None
    if match:
        folder = {k: v for k, v in match.groupdict().items() if v is not None}
        if "input_size" in folder:
            folder["input_size"] = int(folder["input_size"])
    return ReleasedWeights(
        source=path,
        sha256=sha256_of(data),
        container=content.container,
        original=content.original,
        model=options,
        state_dict=_renamed(path, name, content, options),
        default_input_size=released.default_input_size,
        folder=folder,
    )
