"""Reads a PyTorch weights file and writes its tensors as safetensors, for `grasp import-grconvnet`.

usage: python3 read_torch_weights.py SRC DST.safetensors

SRC is a state dict (`torch.save(net.state_dict())`, possibly inside {"state_dict": ...} or
{"model": ...}) or a whole pickled model (`torch.save(net)`, what GR-ConvNet's train_network.py
writes). A pickle is a program, not data: loading one can run any code it names. So the safe
`weights_only` loader is tried first; a whole model is then read by an unpickler that resolves
only the classes a GR-ConvNet file needs (torch.nn modules, tensors, storages, OrderedDict) and
stands in empty modules for the official `inference.models.*` classes, so neither the official
repository nor any code from the file is needed or run. Anything else is refused by name.

Every tensor is written as float32 under its state-dict key; BatchNorm's `num_batches_tracked`
counters and a DataParallel `module.` prefix are dropped. Prints one JSON line: what was read.
Errors go to stderr as one line and exit with status 2.
"""
import ctypes
import json
import pickle
import struct
import sys
import types
import warnings

warnings.filterwarnings("ignore")  # torch warns when numpy is absent; nothing here needs it
import torch  # noqa: E402

OFFICIAL_PREFIXES = ("inference.models", "models.", "grconvnet")
SAFE_BUILTINS = {"set", "frozenset", "dict", "list", "tuple", "object", "getattr"}


class _Stub(torch.nn.Module):
    """Stands in for an official GR-ConvNet class: nn.Module's __setstate__ restores its layers."""


_STUBS = {}


def _stub(module, name):
    key = (module, name)
    if key not in _STUBS:
        _STUBS[key] = type(name, (_Stub,), {"__module__": module})
    return _STUBS[key]


def _allowed(module, name):
    if module in ("collections",) and name == "OrderedDict":
        return True
    if module in ("builtins", "__builtin__") and name in SAFE_BUILTINS:
        return True
    if module == "copyreg" and name == "_reconstructor":
        return True
    if module.startswith(("torch.nn.modules.", "torch.nn.parallel.")) or module == "torch.nn.parameter":
        return True
    if module == "torch._utils" and name.startswith("_rebuild"):
        return True
    if module == "torch" and (name.endswith("Storage") or isinstance(getattr(torch, name, None), torch.dtype)):
        return True
    if module == "torch.storage" and name in ("_load_from_bytes", "UntypedStorage", "TypedStorage"):
        return True
    return False


class _Restricted(pickle.Unpickler):
    def find_class(self, module, name):
        if module.startswith(OFFICIAL_PREFIXES):
            return _stub(module, name)
        if _allowed(module, name):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(
            f"the file refers to {module}.{name}, which a GR-ConvNet model does not use; "
            "refusing to load it (a pickle can run the code it names)"
        )


_restricted_pickle = types.ModuleType("grasp_restricted_pickle")
_restricted_pickle.Unpickler = _Restricted
_restricted_pickle.Pickler = pickle.Pickler
_restricted_pickle.UnpicklingError = pickle.UnpicklingError
_restricted_pickle.load = lambda f, **kw: _Restricted(f, **kw).load()
_restricted_pickle.__name__ = "pickle"


def load(src):
    try:
        return torch.load(src, map_location="cpu", weights_only=True), "state dict"
    except pickle.UnpicklingError:
        pass  # not plain tensors: a whole pickled model, read below
    obj = torch.load(src, map_location="cpu", weights_only=False, pickle_module=_restricted_pickle)
    return obj, f"pickled model ({type(obj).__module__}.{type(obj).__name__})"


def state_dict_of(obj):
    if isinstance(obj, torch.nn.Module):
        return obj.state_dict()
    if isinstance(obj, dict):
        if obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
            return obj
        for key in ("state_dict", "model_state_dict", "model", "net"):
            if key in obj:
                return state_dict_of(obj[key])
    raise ValueError(f"holds a {type(obj).__name__}, neither a model nor a state dict of tensors")


def clean(sd):
    out = {}
    for k, v in sd.items():
        if k.endswith("num_batches_tracked"):
            continue
        if k.startswith("module."):
            k = k[len("module."):]
        out[k] = v.detach().to("cpu", torch.float32).contiguous()
    return out


def write_safetensors(tensors, dst):
    header, offset = {}, 0
    for k in sorted(tensors):
        n = tensors[k].numel() * 4
        header[k] = {"dtype": "F32", "shape": list(tensors[k].shape), "data_offsets": [offset, offset + n]}
        offset += n
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    with open(dst, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for k in sorted(tensors):
            t = tensors[k]
            f.write(ctypes.string_at(t.data_ptr(), t.numel() * 4))


def main(argv):
    if len(argv) != 3:
        raise SystemExit("usage: read_torch_weights.py SRC DST.safetensors")
    src, dst = argv[1], argv[2]
    try:
        obj, how = load(src)
        tensors = clean(state_dict_of(obj))
    except Exception as e:  # every failure becomes one line naming the file
        print(f"{src}: cannot read as a PyTorch file: {type(e).__name__}: {e}", file=sys.stderr)
        raise SystemExit(2)
    write_safetensors(tensors, dst)
    print(json.dumps({"read": how, "tensors": len(tensors), "torch": torch.__version__}))


if __name__ == "__main__":
    main(sys.argv)
