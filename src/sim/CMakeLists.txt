# Owned by the part in this folder; filled in as it is built.
