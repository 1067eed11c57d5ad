"""Read a generated gesture dataset, decode its clips and turn them into network inputs:
``reader`` (on :mod:`aqua_sim.dataset.format`), ``decode``, ``sampling``, ``transforms`` and
``clips`` (the sampler, frame cache and torch ``Dataset``s). Every public name is importable
from this package.

"""

from __future__ import annotations

from aqua_sim.rrcommnet.data.clips import (  # noqa: F401 - the package's API
    EpochSampler,
    FrameCache,
    TrainClips,
    WholeClips,
    loader_generator,
    worker_init,
)
from aqua_sim.rrcommnet.data.decode import (  # noqa: F401 - the package's API
    TEST_RESIZE_RATIO,
    decode_all_frames,
    decode_frames,
    working_size,
)
from aqua_sim.rrcommnet.data.reader import (  # noqa: F401 - the package's API
    ClipRecord,
    DatasetError,
    GestureDataset,
    VideoDecodeError,
    open_dataset,
    read_class_index,
    read_split,
    select_conditions,
    water_summary,
)
from aqua_sim.rrcommnet.data.sampling import (  # noqa: F401 - the package's API
    check_test_phases,
    model_test_chunks,
    test_chunks,
    training_indices,
    training_window,
    whole_clip_frames,
)
from aqua_sim.rrcommnet.data.transforms import (  # noqa: F401 - the package's API
    CLIP_STD_FLOOR,
    CROP_SCALES,
    MIRROR_SAFE_MESSAGES,
    PIXEL_MEAN,
    PIXEL_STD,
    SPLITS,
    TEST_CROPS,
    CenterCropTransform,
    TenCropTransform,
    TrainTransform,
    color_jitter,
    crop,
    five_crop_boxes,
    hflip,
    mirror_partners,
    mirror_permutation,
    multiscale_crop_box,
    normalize,
    normalize_input,
    resize,
    standardize,
    ten_crop,
    to_tensor,
)
