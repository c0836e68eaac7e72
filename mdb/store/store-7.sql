-- mdb store, migration to schema version 7: the descriptor generation bumped once per
-- track's descriptors instead of once per row.
-- Applied after store-6.sql by mdb/store/migrations.py.

-- A track's descriptors are written together, its clip descriptor with its segment windows
-- (about 40 rows a capture): the insert trigger now fires on the clip descriptor only, which
-- every track has, so writing a capture runs one UPDATE of meta instead of one per row
-- (about a fifth of a capture's write). Deletes still bump per row. The generation only has
-- to change whenever the descriptors do: index files compare it for equality.
DROP TRIGGER descriptors_insert;
CREATE TRIGGER descriptors_insert AFTER INSERT ON descriptors WHEN NEW.kind = 'clip'
BEGIN
    UPDATE meta SET value = CAST(value AS INTEGER) + 1 WHERE key = 'generation';
END;
