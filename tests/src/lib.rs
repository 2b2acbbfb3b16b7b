//! Helpers for rtik's cross-process integration tests (the controller and
//! the client run as real processes over iceoryx2). Tests come with the
//! controller-process issue.
