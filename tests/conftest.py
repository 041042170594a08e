"""Shared test helpers."""

import math

import numpy as np
import openpyxl

from coilpath.formation import Body, Formation


def read_sheets(path):
    """All sheets of a workbook as ``{name: [row tuples]}``, closing the file."""
    wb = openpyxl.load_workbook(path, read_only=True)
    try:
        return {ws.title: list(ws.iter_rows(values_only=True)) for ws in wb.worksheets}
    finally:
        wb.close()


def u_turn(gap_y, width=0.3, length=2.2, hole=0.275, shift=0.0):
    """Three bodies: 0 and 2 parallel face to face (centres ``gap_y`` apart, m), 1 joins them.

    Returns the formation and its handle positions, shape (1, 4, 2); ``shift`` moves body
    2's rear handle along x (m). The collision tests' standard near-contact geometry.
    """
    f = Formation([Body(length, width, hole), Body(length, width, hole), Body(length, width, hole)])
    L = length - 2 * hole
    h1 = np.array([0.0, 0.0])
    h2 = np.array([-math.sqrt(L * L - gap_y * gap_y), gap_y])  # body 1 has chord L
    return f, np.array([[h1 + np.array([L, 0.0]), h1, h2, h2 + np.array([L + shift, 0.0])]])
