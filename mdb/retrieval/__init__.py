"""Retrieval: clips and parts of clips that move alike.

``descriptors`` turns target sequences into vectors, ``index`` keeps the faiss files beside the
database (a cache of its descriptors), ``query`` answers clip, part and path queries,
``localise`` places a part inside candidate clips by windowed DTW, ``dtw`` (and its compiled
kernel) compares paths. faiss and numba are imported on first use, not here.
"""
