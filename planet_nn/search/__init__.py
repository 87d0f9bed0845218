"""Localisation search: candidate grids, the map index, sliding-window and hybrid search.

The numpy core (no torch; the rover runtime imports it): ``scorer`` (the SiameseScorer
protocol), ``grid`` (candidate windows), ``ranking`` (top N, NMS), ``index`` and
``index_file`` (the map index, its fingerprints and file), ``onnx_scorer`` (exported
graphs on onnxruntime) and ``adapters`` (``load_model``, ``torch_api``). The torch layer on
top: ``torch_index`` (tensors, weight hashes, the index build), ``sliding``, ``hybrid``,
``baselines``; ``index_command`` is ``planet-nn index``.
"""
