"""The stamp task (visual servoing with OLFC): not built yet, see the open issues."""
