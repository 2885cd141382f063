"""Contact-state labels for demonstrations: simulator truth, gripper heuristic, VLM, noisy oracle.

Every labeler maps an `EpisodeRecord` to (T,) int8 labels; the sparse ones (VLM, noisy oracle)
label frames at 1/3 Hz and fill the rest by nearest-neighbour imputation and a mode filter, as
in the paper's appendix "Contact State Label Acquisition".
"""
