stamo_test(dataset_test SOURCES dataset_test.cc LIBS stamo_data stamo_hdf5 LABELS unit data TIMEOUT 120)
stamo_test(dataset_limits_test SOURCES dataset_limits_test.cc LIBS stamo_data stamo_hdf5 LABELS unit data TIMEOUT 120)
stamo_test(libero_orientation_test SOURCES libero_orientation_test.cc LIBS stamo_data LABELS unit data TIMEOUT 120)
