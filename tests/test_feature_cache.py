import numpy as np

from agents.feature_cache import FeatureCache


def test_keys_tell_images_apart_by_bytes_shape_dtype_and_settings():
    image = np.arange(12, dtype=np.float32).reshape(3, 4)
    key = FeatureCache.key(image, 90.0)
    assert key == FeatureCache.key(image.copy(), 90.0)
    assert key == FeatureCache.key(np.asfortranarray(image), 90.0)         # the same pixels, other memory order
    assert key != FeatureCache.key(image.reshape(4, 3), 90.0)              # same bytes, other shape
    assert key != FeatureCache.key(image.astype(np.int32), 90.0)
    assert key != FeatureCache.key(image, 60.0)
    changed = image.copy()
    changed[1, 2] += 1
    assert key != FeatureCache.key(changed, 90.0)


def test_holds_at_most_limit_entries_dropping_the_oldest():
    cache = FeatureCache(limit=3)
    keys = [FeatureCache.key(np.full(2, i)) for i in range(5)]
    for i, key in enumerate(keys):
        cache[key] = np.array([i])
    assert len(cache) == 3
    assert [key in cache for key in keys] == [False, False, True, True, True]
    assert cache[keys[4]].tolist() == [4]
    cache.clear()
    assert len(cache) == 0
