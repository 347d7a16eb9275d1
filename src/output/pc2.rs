//! PLACEHOLDER — PC2 point caches.
