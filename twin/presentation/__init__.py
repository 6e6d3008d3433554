"""What the presenting parts share: one colour per controller, markdown tables, a matplotlib
figure as PNG bytes.

May use matplotlib, nothing of ``twin``; used by paper, validation, review and bench, never by the
physics. Import the module you need: this package imports nothing (``twin.review`` stays without matplotlib).
"""
