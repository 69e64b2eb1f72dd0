"""Dataset files, synthetic wakes, WAKESET import, slices and the LightningDataModule.

Torch-free imports here; the DataModule lives in ``surrogates.data.datamodule``.
"""

from .dataset import DatasetError, DatasetHeader, WakeDataset, load_dataset, write_dataset
from .sampling import synthesize
from .slices import axis_slices, horizontal_slice, vertical_slice
from .synthetic import SyntheticField, WakeParameters, velocity_at

__all__ = [
    "DatasetError",
    "DatasetHeader",
    "WakeDataset",
    "load_dataset",
    "write_dataset",
    "axis_slices",
    "horizontal_slice",
    "vertical_slice",
    "SyntheticField",
    "WakeParameters",
    "synthesize",
    "velocity_at",
]
