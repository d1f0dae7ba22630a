# Tests of the common/ library (torch-free, fast).
stamo_test(hash_test SOURCES hash_test.cc LIBS stamo_common LABELS unit common)
stamo_test(atomic_file_test SOURCES atomic_file_test.cc LIBS stamo_common LABELS unit common)
stamo_test(text_test SOURCES text_test.cc LIBS stamo_common LABELS unit common)
