"""Reproduction of the paper's study (``ftcontrol reproduce``)."""
