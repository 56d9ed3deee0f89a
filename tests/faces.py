"""The shipped annotated face (resources/faces) for engine tests and benchmarks."""

from tssw.bench._scene import load_face as lfpw_face

__all__ = ["lfpw_face"]
