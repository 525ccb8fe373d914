#!/usr/bin/env python3
"""Prints "WIDTH HEIGHT DISTINCT_COLOURS NON_BACKGROUND_FRACTION" of a PNG (PIL), for the
design-tool test: a blank or near-blank plot has few colours and little ink."""
import sys
from collections import Counter

from PIL import Image

image = Image.open(sys.argv[1]).convert("RGB")
pixels = list(image.getdata())
counts = Counter(pixels)
background, background_count = counts.most_common(1)[0]
print(image.width, image.height, len(counts), 1.0 - background_count / len(pixels))
