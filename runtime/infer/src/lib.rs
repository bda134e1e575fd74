//! AWDA model loading and inference with tract (work in progress).
