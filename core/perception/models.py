"""Load ONNX models named in ``models/manifest.json``, verifying each file's SHA-256 first.

Models are never downloaded at run time: the files are committed under ``models/`` and the
manifest records where each came from, its licence, its tensors and its checksum. A file that is
missing or whose checksum differs raises :class:`~.errors.ModelFileError` *before* onnxruntime
sees it, with a message naming the file and what to do.

A manifest entry (JSON)::

    {"name": "centernet", "file": "centernet.onnx", "sha256": "…", "adapter": "centernet",
     "inputs": [{"name": "tower_0/images:0", "dtype": "float32", "shape": [1, 512, 512, 3]}],
     "outputs": [{"name": "tower_0/detections", "dtype": "float32", "shape": [1, 100, 6]}],
     "preprocess": {…optional overrides of the adapter's defaults…}, "source": {…}, "licence": "…"}

Other models (a YOLOv8-pose export, a YOLO detector, a vehicle-keypoint model) are plugged in by
adding the file and such an entry; ``adapter`` picks the code that reads its tensors.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from .errors import ModelFileError
from .timing import StageTimer

log = logging.getLogger(__name__)

#: ``models/`` at the repository root (this file is ``core/perception/models.py``).
DEFAULT_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
MANIFEST_NAME = "manifest.json"

GraphOptimization = Literal["disable", "basic", "extended", "all"]
_OPT_LEVELS = {
    "disable": ort.GraphOptimizationLevel.ORT_DISABLE_ALL,
    "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
    "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
    "all": ort.GraphOptimizationLevel.ORT_ENABLE_ALL,
}


@dataclass(frozen=True)
class SessionConfig:
    """onnxruntime tuning. ``intra_op_threads=0`` lets onnxruntime use every core.

    ``allow_spinning=False`` (the default) makes idle pool threads sleep instead of spinning between
    runs: the stage makes many small model calls with decoding and pre/post-processing in between,
    and workers share machines. Measured at 720p on the 2-core box (docs/perception.md): 11.3 vs
    7.2 frames/s, 136 vs 229 CPU-ms per frame, with other processes running.
    """

    intra_op_threads: int = 0
    inter_op_threads: int = 1
    graph_optimization: GraphOptimization = "all"
    allow_spinning: bool = False

    def session_options(self) -> ort.SessionOptions:
        options = ort.SessionOptions()
        options.intra_op_num_threads = self.intra_op_threads
        options.inter_op_num_threads = self.inter_op_threads
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.graph_optimization_level = _OPT_LEVELS[self.graph_optimization]
        options.add_session_config_entry("session.intra_op.allow_spinning", "1" if self.allow_spinning else "0")
        return options


@dataclass(frozen=True)
class TensorSpec:
    """One input or output: its name, element type and shape (``-1`` or a name for a free axis)."""

    name: str
    dtype: str
    shape: tuple[int | str, ...]
    layout: str = ""


@dataclass(frozen=True)
class ModelSpec:
    """A manifest entry."""

    name: str
    file: str
    sha256: str
    adapter: str
    inputs: tuple[TensorSpec, ...]
    outputs: tuple[TensorSpec, ...]
    preprocess: Mapping[str, Any] = field(default_factory=dict)
    entry: Mapping[str, Any] = field(default_factory=dict, repr=False)


def sha256_of(path: Path, chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file, read in chunks."""
    digest = hashlib.sha256()
    with path.open("rb") as stream:
        while chunk := stream.read(chunk_bytes):
            digest.update(chunk)
    return digest.hexdigest()


def _tensor_specs(entry: Mapping[str, Any], key: str, manifest: Path) -> tuple[TensorSpec, ...]:
    try:
        return tuple(
            TensorSpec(
                name=str(t["name"]), dtype=str(t["dtype"]), shape=tuple(t["shape"]), layout=str(t.get("layout", ""))
            )
            for t in entry.get(key, [])
        )
    except (KeyError, TypeError) as exc:
        raise ModelFileError(
            manifest, f"model {entry.get('name')!r}: each of {key} needs name, dtype and shape ({exc})"
        ) from exc


def read_manifest(models_dir: Path | None = None) -> dict[str, ModelSpec]:
    """Parse ``models_dir/manifest.json`` into specs keyed by model name."""
    manifest = (models_dir or DEFAULT_MODELS_DIR) / MANIFEST_NAME
    if not manifest.is_file():
        raise ModelFileError(manifest, "the model manifest is missing; restore models/ from the repository")
    try:
        data = json.loads(manifest.read_text())
        entries = data["models"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ModelFileError(manifest, f"not a model manifest ({exc}); restore it from the repository") from exc
    specs: dict[str, ModelSpec] = {}
    for entry in entries:
        try:
            spec = ModelSpec(
                name=str(entry["name"]),
                file=str(entry["file"]),
                sha256=str(entry["sha256"]).lower(),
                adapter=str(entry["adapter"]),
                inputs=_tensor_specs(entry, "inputs", manifest),
                outputs=_tensor_specs(entry, "outputs", manifest),
                preprocess=dict(entry.get("preprocess", {})),
                entry=entry,
            )
        except (KeyError, TypeError) as exc:
            raise ModelFileError(
                manifest, f"entry {entry!r:.80} lacks {exc}: every model needs name, file, sha256 and adapter"
            ) from exc
        specs[spec.name] = spec
    return specs


class LoadedModel:
    """An onnxruntime session with its manifest entry; ``run`` adds its time to ``model:<name>``."""

    def __init__(self, spec: ModelSpec, session: ort.InferenceSession, path: Path) -> None:
        self.spec = spec
        self.session = session
        self.path = path
        self.input_names = [i.name for i in session.get_inputs()]
        self.output_names = [o.name for o in session.get_outputs()]
        self.timer: StageTimer | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    def input_shape(self, index: int = 0) -> tuple[int | str | None, ...]:
        """The session's shape for an input; free axes are strings or ``None``."""
        return tuple(self.session.get_inputs()[index].shape)

    def run(self, feeds: Mapping[str, NDArray[Any]], outputs: Sequence[str] | None = None) -> list[NDArray[Any]]:
        clock = self.timer.clock if self.timer is not None else time.perf_counter
        start = clock()
        result = self.session.run(list(outputs) if outputs is not None else None, dict(feeds))
        if self.timer is not None:
            self.timer.add(f"model:{self.spec.name}", clock() - start)
        return [np.asarray(r) for r in result]


def cpu_has_vnni(cpuinfo: str | None = None) -> bool | None:
    """Whether the x86 CPU has VNNI (``avx512_vnni`` or ``avx_vnni`` in /proc/cpuinfo's flags); ``None`` when
    that cannot be told (not Linux, not x86). ``cpuinfo`` is the file's text, read when not given."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return None
    flags = next((line.split(":", 1)[1].split() for line in cpuinfo.splitlines() if line.startswith("flags")), None)
    if flags is None:
        return None
    return "avx512_vnni" in flags or "avx_vnni" in flags


def _warn_if_int8_without_vnni(spec: ModelSpec) -> None:
    """int8 convolutions on x86 without VNNI go through onnxruntime's U8S8 kernels, whose 16-bit intermediate sums
    can saturate (pre-VNNI AVX2 / AVX-512): the model then loses accuracy. Say so once when such a model loads."""
    if spec.entry.get("precision") == "int8" and cpu_has_vnni() is False:
        log.warning(
            "%s is an int8 model and this CPU has no VNNI: its 8-bit dot products may saturate and lose accuracy "
            "(measured only on a VNNI CPU, docs/perception.md); set PERCEPTION_DETECTOR=nanodet for the float model",
            spec.name,
        )


def load_model(name: str, *, models_dir: Path | None = None, config: SessionConfig | None = None) -> LoadedModel:
    """Verify and open the model ``name`` of the manifest in ``models_dir`` (default: ``models/``).

    Raises :class:`ModelFileError` when the manifest has no such model, the file is missing, its
    SHA-256 differs from the manifest, or onnxruntime cannot open it.
    """
    directory = models_dir or DEFAULT_MODELS_DIR
    specs = read_manifest(directory)
    if name not in specs:
        raise ModelFileError(
            directory / MANIFEST_NAME,
            f"no model named {name!r} (known: {', '.join(sorted(specs)) or 'none'}); "
            "add an entry for it or pick one of those",
        )
    spec = specs[name]
    path = directory / spec.file
    if not path.is_file():
        raise ModelFileError(
            path,
            f"model file for {name!r} is missing; restore it from the repository "
            "(git checkout models/) or rebuild it with tools/convert_models/convert.sh",
        )
    actual = sha256_of(path)
    if actual != spec.sha256:
        raise ModelFileError(
            path,
            f"checksum mismatch for {name!r}: the file's SHA-256 is {actual}, the manifest expects "
            f"{spec.sha256}; the file is corrupt or was replaced — restore it (git checkout models/) "
            "or, if you changed it on purpose, update models/manifest.json",
        )
    try:
        session = ort.InferenceSession(
            str(path), (config or SessionConfig()).session_options(), providers=["CPUExecutionProvider"]
        )
    except Exception as exc:  # onnxruntime raises its own (pybind) exception types
        raise ModelFileError(path, f"onnxruntime cannot open {name!r}: {exc}") from exc
    _warn_if_int8_without_vnni(spec)
    return LoadedModel(spec, session, path)
