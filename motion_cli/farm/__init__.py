"""Running a batch's inputs on more than one machine: a Dask cluster
(:mod:`dask_batch`) and a Flamenco farm (``motion-continuation.js``, :mod:`flamenco`)."""
