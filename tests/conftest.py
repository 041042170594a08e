"""Shared test helpers."""

import openpyxl


def read_sheets(path):
    """All sheets of a workbook as ``{name: [row tuples]}``, closing the file."""
    wb = openpyxl.load_workbook(path, read_only=True)
    try:
        return {ws.title: list(ws.iter_rows(values_only=True)) for ws in wb.worksheets}
    finally:
        wb.close()
