"""``python -m ftcontrol.reproduction.doc_numbers``: every registered number, its value and what it is."""
from .registry import NUMBERS, text

for key, number in NUMBERS.items():  # a listing for authors of docs pages
    print(f"{key:28s} {text(key):>14s}  {number.what}")
