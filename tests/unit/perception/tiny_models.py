"""Tiny ONNX models built with the ``onnx`` helper: each returns a fixed tensor of a known layout.

The output does not depend on the image (it is ``value + 0 × max(input)``), so a test knows exactly
what the adapter must decode, while onnxruntime still runs a real graph with a real input.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from onnx import TensorProto, helper, numpy_helper, save_model


def constant_model(
    path: Path,
    value: np.ndarray,
    *,
    input_name: str = "images",
    input_shape: tuple[int, ...] = (1, 3, 64, 64),
    input_type: int = TensorProto.FLOAT,
    output_name: str = "output0",
) -> Path:
    """Write a model whose single output is always ``value`` (float32)."""
    value = np.asarray(value, dtype=np.float32)
    nodes = []
    source = input_name
    if input_type != TensorProto.FLOAT:
        nodes.append(helper.make_node("Cast", [input_name], ["as_float"], to=TensorProto.FLOAT))
        source = "as_float"
    nodes += [
        helper.make_node("ReduceMax", [source], ["largest"], keepdims=0),
        helper.make_node("Mul", ["largest", "zero"], ["nothing"]),
        helper.make_node("Add", ["value", "nothing"], [output_name]),
    ]
    graph = helper.make_graph(
        nodes,
        "constant",
        [helper.make_tensor_value_info(input_name, input_type, list(input_shape))],
        [helper.make_tensor_value_info(output_name, TensorProto.FLOAT, list(value.shape))],
        initializer=[
            numpy_helper.from_array(value, "value"),
            numpy_helper.from_array(np.zeros((), np.float32), "zero"),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="perception-tests")
    model.ir_version = 8
    save_model(model, str(path))
    return path


def write_manifest(models_dir: Path, entries: list[dict[str, Any]]) -> Path:
    """``manifest.json`` for ``entries`` (name, file, adapter, …), with each file's real sha256."""
    for entry in entries:
        entry.setdefault("sha256", hashlib.sha256((models_dir / entry["file"]).read_bytes()).hexdigest())
        entry.setdefault("inputs", [])
        entry.setdefault("outputs", [])
    path = models_dir / "manifest.json"
    path.write_text(json.dumps({"format": 1, "models": entries}))
    return path


def constant_outputs_model(
    path: Path,
    outputs: dict[str, np.ndarray],
    *,
    input_name: str = "images",
    input_shape: tuple[int, ...] = (1, 3, 64, 64),
) -> Path:
    """Like :func:`constant_model`, with several outputs: each named output is always its value (float32)."""
    nodes = [
        helper.make_node("ReduceMax", [input_name], ["largest"], keepdims=0),
        helper.make_node("Mul", ["largest", "zero"], ["nothing"]),
    ]
    initializers = [numpy_helper.from_array(np.zeros((), np.float32), "zero")]
    graph_outputs = []
    for n, (name, value) in enumerate(outputs.items()):
        value = np.asarray(value, dtype=np.float32)
        initializers.append(numpy_helper.from_array(value, f"value{n}"))
        nodes.append(helper.make_node("Add", [f"value{n}", "nothing"], [name]))
        graph_outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, list(value.shape)))
    graph = helper.make_graph(
        nodes,
        "constants",
        [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, list(input_shape))],
        graph_outputs,
        initializer=initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="perception-tests")
    model.ir_version = 8
    save_model(model, str(path))
    return path
