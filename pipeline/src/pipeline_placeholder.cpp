// Placeholder translation unit; area sources live beside it.
