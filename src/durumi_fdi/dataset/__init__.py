"""Labelled datasets: processed flights (MCAP) into flat, typed Parquet tables with a dataset card."""

from durumi_fdi.dataset.export import export_dataset

__all__ = ["export_dataset"]
