"""Training logic: the LightningModule (``module``), callbacks, config checks, run entry points."""
