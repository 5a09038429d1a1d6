"""Patch a TFJS graph-model JSON so that tf2onnx 1.16.1 (on TensorFlow 2.15) can read it.

The TFJS converter drops attributes that TensorFlow's op registry requires when tf2onnx
re-imports each node into a mini ``GraphDef`` for shape inference:

* ``_FusedConv2D`` needs ``TArgs`` (one ``DT_FLOAT`` per extra input after the image and the
  filter: bias, PReLU alpha, ...) and ``num_args``; ``FusedDepthwiseConv2dNative`` needs
  ``num_args`` only (TensorFlow 2.15's registry entry for it has no ``TArgs`` and logs an error
  when one is given);
* ``TopKV2`` needs its defaulted type attributes ``Tk`` and ``index_type`` (``DT_INT32``)
  written out.

Optionally the input placeholder's height and width are made dynamic (``-1``) so one ONNX file
serves several input sizes (MoveNet MultiPose: any multiple of 32).

    python patch_tfjs.py IN.json OUT.json [--dynamic-hw INPUT_NAME]

The weights file named in the manifest (``*.bin``) must sit beside ``OUT.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

FUSED_CONV_OPS = ("_FusedConv2D", "FusedDepthwiseConv2dNative")


def patch_graph(model: dict[str, Any], dynamic_hw: str | None = None) -> dict[str, int]:
    """Patch ``model`` (a parsed TFJS model.json) in place; return how many nodes of each kind changed."""
    counts = {"fused_conv": 0, "topk": 0, "placeholder": 0}
    for node in _graph_nodes(model):
        attr = node.setdefault("attr", {})
        if node["op"] in FUSED_CONV_OPS:
            _patch_fused_conv(node, attr)
            counts["fused_conv"] += 1
        elif node["op"] == "TopKV2":
            attr.setdefault("Tk", {"type": "DT_INT32"})
            attr.setdefault("index_type", {"type": "DT_INT32"})
            counts["topk"] += 1
        elif node["op"] == "Placeholder" and dynamic_hw is not None and node["name"] == dynamic_hw:
            _make_hw_dynamic(node["name"], attr["shape"]["shape"]["dim"])
            counts["placeholder"] += 1
    if dynamic_hw is not None:
        if counts["placeholder"] != 1:
            raise ValueError(f"no Placeholder named {dynamic_hw!r} in the graph")
        for signature_input in model.get("signature", {}).get("inputs", {}).values():
            if signature_input["name"].split(":")[0] == dynamic_hw:
                _make_hw_dynamic(dynamic_hw, signature_input["tensorShape"]["dim"], check=False)
    return counts


def _graph_nodes(model: dict[str, Any]) -> list[dict[str, Any]]:
    """The nodes of the graph and of its library's functions."""
    nodes = list(model["modelTopology"]["node"])
    for function in model["modelTopology"].get("library", {}).get("function", []):
        nodes.extend(function.get("nodeDef", []))
    return nodes


def _patch_fused_conv(node: dict[str, Any], attr: dict[str, Any]) -> None:
    """``num_args`` (and ``TArgs`` for ``_FusedConv2D``) of a fused convolution: its inputs after the image
    and the filter."""
    data_inputs = [name for name in node.get("input", []) if not name.startswith("^")]
    extra = len(data_inputs) - 2
    if extra < 1:
        raise ValueError(f"{node['name']}: a fused convolution with {len(data_inputs)} inputs")
    attr["num_args"] = {"i": str(extra)}
    if node["op"] == "_FusedConv2D":  # the depthwise op's registry entry has no TArgs
        attr["TArgs"] = {"list": {"type": ["DT_FLOAT"] * extra}}


def _make_hw_dynamic(name: str, dims: list[dict[str, Any]], check: bool = True) -> None:
    """Set the height and width of an NHWC shape's ``dims`` to -1 (``check``: it must have 4)."""
    if check and len(dims) != 4:
        raise ValueError(f"{name}: expected a 4-D NHWC placeholder, got {len(dims)} dims")
    dims[1]["size"] = "-1"
    dims[2]["size"] = "-1"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("source", type=Path)
    parser.add_argument("target", type=Path)
    parser.add_argument("--dynamic-hw", metavar="INPUT_NAME", help="make this placeholder's H and W dynamic")
    args = parser.parse_args()
    model = json.loads(args.source.read_text())
    counts = patch_graph(model, args.dynamic_hw)
    args.target.write_text(json.dumps(model))
    print(f"{args.source.name}: patched {counts}")


if __name__ == "__main__":
    main()
