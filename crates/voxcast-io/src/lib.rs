//! Volume file formats for voxcast.
