-- 0001: placeholder until the store lands
SELECT 1;
